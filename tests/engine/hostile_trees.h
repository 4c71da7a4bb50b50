// Test support for engine/ tests of hostile trees: tree objects written byte by byte (so they can
// hold the names libgit2's tree builder refuses), commits of them, and branches plain git points
// at them, as a fetch by plain git would leave them.
#pragma once

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include "engine/tree_check.h"
#include "tests/engine/fixture.h"

namespace skl::testing {

struct Entry {
  std::string mode;  // as git writes it: "100644", "40000", "120000"
  std::string name;
  git_oid id;
};

class HostileTrees : public skl::testing::RepoTest {
 protected:
  git_oid write_object(const std::string& content, git_object_t type) {
    git_odb* raw = nullptr;
    engine::git::check(git_repository_odb(&raw, impl().raw()), "odb");
    engine::git::Odb odb(raw);
    git_oid id;
    engine::git::check(git_odb_write(&id, odb.get(), content.data(), content.size(), type), "writing an object");
    return id;
  }
  git_oid blob(const std::string& text) { return write_object(text, GIT_OBJECT_BLOB); }
  // A tree object written byte by byte: libgit2's tree builder would refuse these names.
  git_oid tree(std::vector<Entry> entries) {
    auto key = [](const Entry& e) { return e.name + (e.mode == "40000" ? "/" : ""); };
    std::stable_sort(entries.begin(), entries.end(), [&](const Entry& a, const Entry& b) { return key(a) < key(b); });
    std::string raw;
    for (const auto& e : entries) {
      raw += e.mode + " " + e.name;
      raw.push_back('\0');
      raw.append(reinterpret_cast<const char*>(e.id.id), GIT_OID_RAWSZ);
    }
    return write_object(raw, GIT_OBJECT_TREE);
  }
  // HEAD's tree with `extra` entries added at the top.
  git_oid head_tree_plus(const std::vector<Entry>& extra) {
    engine::git::Commit c = engine::git::lookup_commit(impl().raw(), *impl().head_commit());
    engine::git::Tree t = engine::git::commit_tree(c.get());
    std::vector<Entry> entries = extra;
    for (size_t i = 0; i < git_tree_entrycount(t.get()); ++i) {
      const git_tree_entry* e = git_tree_entry_byindex(t.get(), i);
      char mode[16];
      std::snprintf(mode, sizeof mode, "%o", static_cast<unsigned>(git_tree_entry_filemode_raw(e)));
      entries.push_back({mode, git_tree_entry_name(e), *git_tree_entry_id(e)});
    }
    return tree(entries);
  }
  // A commit of `tree` on HEAD, on no ref.
  std::string commit_of(const git_oid& tree_id) {
    engine::git::Tree t = engine::git::lookup_tree(impl().raw(), tree_id);
    engine::git::Commit parent = engine::git::lookup_commit(impl().raw(), *impl().head_commit());
    const git_commit* parents[1] = {parent.get()};
    engine::git::Signature sig = impl().signature();
    git_oid id;
    engine::git::check(git_commit_create(&id, impl().raw(), nullptr, sig.get(), sig.get(), "UTF-8", "hostile\n", t.get(), 1, parents),
               "commit");
    return engine::git::hex(id);
  }
  // A branch `name` at HEAD plus `extra`, made with plain git as a fetch by plain git would.
  std::string hostile_branch(const std::string& name, const std::vector<Entry>& extra) {
    std::string c = commit_of(head_tree_plus(extra));
    auto r = git("update-ref refs/heads/" + name + " " + c);
    EXPECT_EQ(r.exit_code, 0) << r.output;
    return c;
  }
  // ../outside/x from the working tree: where a `..` entry would write.
  std::string outside() { return (std::filesystem::path(dir()).parent_path() / "outside").string(); }
  std::vector<Entry> dotdot_writing(const std::string& file) {
    git_oid inner = tree({{"100644", file, blob("planted\n")}});
    return {{"40000", "..", tree({{"40000", "outside", inner}})}};
  }
  std::string problem_of(const git_oid& t) {
    auto p = impl().trees().check(t, 1);
    return p.empty() ? "" : p.front().path + ": " + p.front().reason;
  }
};

}  // namespace skl::testing
