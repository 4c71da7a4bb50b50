// Test support for engine/: a skl repository built by code in a fresh temp dir per test, with a
// fixed identity, plus small helpers to write skills and read refs and trees back.
#pragma once

#include <gtest/gtest.h>

#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "engine/git.h"
#include "engine/index.h"
#include "engine/repo.h"
#include "engine/repo_impl.h"
#include "engine/skills.h"
#include "tests/support/temp_dir.h"

namespace skl::testing {

// The value of a Result, or an exception naming the error (GoogleTest reports it as a failure of
// the test with the message).
template <typename T>
T must(Result<T> r, const char* what = "operation") {
  if (!r) throw std::runtime_error(std::string(what) + " failed: " + r.error().message +
                                   (r.error().hint.empty() ? "" : " (hint: " + r.error().hint + ")"));
  return std::move(r).value();
}

// Asserts `r` failed with `kind` and a message containing `part`.
template <typename T>
::testing::AssertionResult fails_with(const Result<T>& r, ErrorKind kind, const std::string& part) {
  if (r) return ::testing::AssertionFailure() << "expected an error containing \"" << part << "\", got success";
  if (r.error().kind != kind)
    return ::testing::AssertionFailure() << "wrong error kind " << static_cast<int>(r.error().kind) << ": "
                                         << r.error().message;
  if (r.error().message.find(part) == std::string::npos)
    return ::testing::AssertionFailure() << "message \"" << r.error().message << "\" lacks \"" << part << "\"";
  return ::testing::AssertionSuccess();
}

inline engine::OpContext test_context() {
  engine::OpContext ctx;
  ctx.command_line = "skl-unit-tests";
  ctx.identity = engine::Identity{"Test User", "test@example.com"};
  ctx.lock_timeout_ms = 10000;
  return ctx;
}

// A skill source: header, docstring and a body line.
inline std::string skill_source(const std::string& name, const std::string& body = "pass",
                                const std::string& doc = "Does a thing.") {
  return "def " + name + "(obj):\n    \"\"\"" + doc + "\"\"\"\n    " + body + "\n";
}

class RepoTest : public ::testing::Test {
 protected:
  void SetUp() override {
    m_dir = m_tmp / "repo";
    auto r = engine::Repo::init(m_dir, test_context());
    ASSERT_TRUE(r) << r.error().message;
    m_repo.emplace(std::move(r).value());
  }

  engine::Repo& repo() { return *m_repo; }
  engine::RepoImpl& impl() { return m_repo->impl(); }
  const std::string& dir() const { return m_dir; }

  // Closes and opens the repository again (what a new skl process sees).
  void reopen() {
    m_repo.reset();
    m_repo.emplace(must(engine::Repo::open(m_dir, test_context()), "open"));
  }

  engine::CommitResult propose(const std::string& name, const std::string& doc = "Does a thing.") {
    return must(engine::propose_skill(repo(), name, skill_source(name, "...", doc), "propose " + name), "propose");
  }
  engine::CommitResult edit(const std::string& name, const std::string& body, const std::string& message = "") {
    return must(engine::edit_skill(repo(), name, skill_source(name, body), message, std::nullopt), "edit");
  }

  std::string head() const {
    auto h = m_repo->impl().head_commit();
    return h ? engine::git::hex(*h) : std::string();
  }
  std::string ref(const std::string& name) const {
    auto h = m_repo->impl().ref_target(name);
    return h ? engine::git::hex(*h) : std::string();
  }
  engine::View view() const { return m_repo->impl().read_view(); }

  // A file in the tree of `commit` (default HEAD), or nullopt.
  std::optional<std::string> file_at(const std::string& path, const std::string& commit = "") {
    auto id = commit.empty() ? impl().head_commit() : engine::git::parse_oid(commit);
    engine::git::Commit c = engine::git::lookup_commit(impl().raw(), *id);
    engine::git::Tree t = engine::git::commit_tree(c.get());
    return engine::git::read_blob_at(impl().raw(), t.get(), path);
  }
  std::vector<std::string> parents_of(const std::string& commit) {
    engine::git::Commit c = engine::git::lookup_commit(impl().raw(), *engine::git::parse_oid(commit));
    std::vector<std::string> out;
    for (unsigned i = 0; i < git_commit_parentcount(c.get()); ++i) out.push_back(engine::git::hex(*git_commit_parent_id(c.get(), i)));
    return out;
  }
  std::string message_of(const std::string& commit) {
    engine::git::Commit c = engine::git::lookup_commit(impl().raw(), *engine::git::parse_oid(commit));
    return git_commit_message(c.get());
  }

  // Runs plain git in the working tree (no user or system configuration).
  CommandResult git(const std::string& args) {
    return run_command("git -C " + shell_quote(m_dir) + " -c user.name='Plain Git' -c user.email=plain@example.com " + args +
                       " 2>&1");
  }

  // An index built from history alone in a file of its own, dumped.
  std::string rebuilt_dump() {
    std::string path = m_tmp / ("fresh-" + std::to_string(++m_fresh) + ".db");
    engine::Index fresh(impl(), path);
    fresh.rebuild();
    return fresh.dump();
  }
  std::string incremental_dump() { return impl().updated_index().dump(); }

  TempDir m_tmp{"skl-unit"};
  std::string m_dir;
  std::optional<engine::Repo> m_repo;
  int m_fresh = 0;
};

}  // namespace skl::testing
