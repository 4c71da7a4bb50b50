// Teaching-session records (sessions/<id>/session.json and turn-NNN.json on refs/skl/sessions/*,
// engine/teach.cpp): `skl push --sessions` shares them, so a fetched session is a stranger's
// bytes, read by `skl session list/show`, `skl status` and every teaching command. The input is
// the session record, then up to 8 turn records, separated by NUL bytes; it is committed on a
// session ref of a real repository (objects in memory: libgit2's mempack) and read back through
// load_session and list_sessions. Any records give a session or an Error, never a crash.
#include <git2.h>
#include <git2/sys/mempack.h>

#include <cstdio>
#include <vector>

#include "engine/repo.h"
#include "engine/repo_impl.h"
#include "engine/teach.h"
#include "tests/fuzz/fuzz_support.h"

using namespace skl;

namespace {

const char* k_id = "fuzz-session";

struct Fixture {
  std::optional<engine::Repo> repo;
  git_odb_backend* mempack = nullptr;

  Fixture() {
    engine::OpContext ctx;
    ctx.command_line = "fuzz_session";
    ctx.identity = engine::Identity{"Fuzz", "fuzz@example.com"};
    auto r = engine::Repo::init(fuzz::scratch_dir() + "/repo", ctx);
    if (!r) fuzz::broken("cannot create the repository", r.error().message);
    repo.emplace(std::move(*r));
    git_odb* odb = nullptr;
    if (git_repository_odb(&odb, raw()) < 0 || git_mempack_new(&mempack) < 0 || git_odb_add_backend(odb, mempack, 1000) < 0)
      fuzz::broken("cannot add the in-memory object database", git_error_last() ? git_error_last()->message : "");
    git_odb_free(odb);
  }
  git_repository* raw() { return repo->impl().raw(); }
};

git_oid blob(git_repository* r, std::string_view text) {
  git_oid id;
  if (git_blob_create_from_buffer(&id, r, text.data(), text.size()) < 0) fuzz::broken("blob", "");
  return id;
}

git_oid tree(git_repository* r, const std::vector<std::pair<std::string, std::pair<git_oid, git_filemode_t>>>& entries) {
  git_treebuilder* b = nullptr;
  if (git_treebuilder_new(&b, r, nullptr) < 0) fuzz::broken("treebuilder", "");
  for (const auto& [name, e] : entries)
    if (git_treebuilder_insert(nullptr, b, name.c_str(), &e.first, e.second) < 0) fuzz::broken("tree entry", name);
  git_oid id;
  if (git_treebuilder_write(&id, b) < 0) fuzz::broken("tree", "");
  git_treebuilder_free(b);
  return id;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, size_t size) {
  static Fixture f;
  git_repository* r = f.raw();
  std::string_view text = fuzz::text_of(data, size);
  std::vector<std::string_view> parts;
  for (size_t start = 0; parts.size() < 9;) {
    size_t z = text.find('\0', start);
    parts.push_back(text.substr(start, z == std::string_view::npos ? std::string_view::npos : z - start));
    if (z == std::string_view::npos) break;
    start = z + 1;
  }
  std::vector<std::pair<std::string, std::pair<git_oid, git_filemode_t>>> files;
  files.push_back({"session.json", {blob(r, parts[0]), GIT_FILEMODE_BLOB}});
  for (size_t i = 1; i < parts.size(); ++i) {
    char name[32];
    std::snprintf(name, sizeof name, "turn-%03zu.json", i);
    files.push_back({name, {blob(r, parts[i]), GIT_FILEMODE_BLOB}});
  }
  git_oid inner = tree(r, files);
  git_oid sessions = tree(r, {{k_id, {inner, GIT_FILEMODE_TREE}}});
  git_oid root = tree(r, {{"sessions", {sessions, GIT_FILEMODE_TREE}}});
  git_tree* t = nullptr;
  git_signature* sig = nullptr;
  if (git_tree_lookup(&t, r, &root) < 0 || git_signature_new(&sig, "Fuzz", "fuzz@example.com", 1700000000, 0) < 0)
    fuzz::broken("tree lookup", "");
  git_oid commit;
  if (git_commit_create(&commit, r, nullptr, sig, sig, nullptr, "generate place (session fuzz)\n\nSkl-Turn: 1\n", t, 0,
                        nullptr) < 0)
    fuzz::broken("commit", git_error_last() ? git_error_last()->message : "");
  git_signature_free(sig);
  git_tree_free(t);
  git_reference* ref = nullptr;
  if (git_reference_create(&ref, r, (std::string("refs/skl/sessions/") + k_id).c_str(), &commit, 1, "fuzz") < 0)
    fuzz::broken("ref", git_error_last() ? git_error_last()->message : "");
  git_reference_free(ref);

  auto s = engine::load_session(*f.repo, k_id);
  if (s) {
    SKL_FUZZ_REQUIRE(s->turns.size() <= parts.size() - 1, std::string(parts[0]));
    // Every consumer shows a turn by its chosen candidate (Turn::current()).
    for (const auto& turn : s->turns)
      SKL_FUZZ_REQUIRE(turn.chosen >= 0 && static_cast<size_t>(turn.chosen) < turn.candidates.size(),
                       std::string(text));
  }
  (void)engine::list_sessions(*f.repo);
  git_mempack_reset(f.mempack);
  return 0;
}
