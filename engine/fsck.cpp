#include "engine/fsck.h"

#include <unistd.h>

#include <filesystem>
#include <set>
#include <unordered_set>

#include "engine/index.h"
#include "engine/lock.h"
#include "engine/repo_impl.h"
#include "engine/skills.h"

namespace skl::engine {
namespace fs = std::filesystem;
namespace {

struct Walker {
  RepoImpl& r;
  FsckReport& rep;
  std::unordered_set<std::string> seen;

  // `depth` stops the recursion where the unsafe-path check (below) reports a tree too deep.
  void tree(const git_oid& id, const std::string& where, size_t depth = 0) {
    if (depth > TreeChecker::k_max_depth) return;
    std::string h = git::hex(id);
    if (!seen.insert(h).second) return;
    git_tree* raw = nullptr;
    if (git_tree_lookup(&raw, r.raw(), &id) < 0) {
      rep.problems.push_back("tree " + h + " (" + where + "): " + git::last_error_message());
      return;
    }
    git::Tree t(raw);
    ++rep.trees;
    git_odb* odb_raw = nullptr;
    git::check(git_repository_odb(&odb_raw, r.raw()), "opening the object database");
    git::Odb odb(odb_raw);
    for (size_t i = 0; i < git_tree_entrycount(t.get()); ++i) {
      const git_tree_entry* e = git_tree_entry_byindex(t.get(), i);
      std::string path = where + "/" + git_tree_entry_name(e);
      if (git_tree_entry_type(e) == GIT_OBJECT_TREE) {
        tree(*git_tree_entry_id(e), path, depth + 1);
      } else if (git_tree_entry_type(e) == GIT_OBJECT_BLOB) {
        std::string bh = git::hex(*git_tree_entry_id(e));
        if (!seen.insert(bh).second) continue;
        ++rep.blobs;
        if (!git_odb_exists(odb.get(), git_tree_entry_id(e))) rep.problems.push_back("blob " + bh + " (" + path + "): missing");
      }
    }
  }
};

void check_tip_records(RepoImpl& r, const std::string& ref, const git_oid& tip, FsckReport& rep) {
  git::Commit c = git::lookup_commit(r.raw(), tip);
  git::Tree t = git::commit_tree(c.get());
  std::string at = " (at " + ref.substr(ref.rfind('/') + 1) + ")";
  if (!git::blob_id_at(t.get(), format::k_config_path)) rep.problems.push_back("skl.json: missing" + at);
  // Every record file.
  for (const char* dir : {"skills", "tasks", "scenes"}) {
    auto sub = git::subtree_id(t.get(), dir);
    if (!sub) continue;
    git::Tree st = git::lookup_tree(r.raw(), *sub);
    for (size_t i = 0; i < git_tree_entrycount(st.get()); ++i) {
      const git_tree_entry* e = git_tree_entry_byindex(st.get(), i);
      std::string path = std::string(dir) + "/" + git_tree_entry_name(e);
      if (git_tree_entry_type(e) != GIT_OBJECT_BLOB) {
        rep.problems.push_back(path + ": unexpected directory" + at);
        continue;
      }
      bool json = path.size() > 5 && path.compare(path.size() - 5, 5, ".json") == 0;
      bool py = path.size() > 3 && path.compare(path.size() - 3, 3, ".py") == 0;
      if (json) {
        if (auto st2 = format::validate_record(path, git::read_blob(r.raw(), *git_tree_entry_id(e))); !st2)
          rep.problems.push_back(st2.error().message + at);
      } else if (py && std::string(dir) == "skills") {
        std::string stem = path.substr(7, path.size() - 10);
        if (!git::blob_id_at(t.get(), "skills/" + stem + ".json"))
          rep.problems.push_back(path + ": no record skills/" + stem + ".json" + at);
        else if (auto src = check_skill_source(stem, git::read_blob(r.raw(), *git_tree_entry_id(e)), false); !src)
          rep.problems.push_back(path + ": " + src.error().message + at);
      } else {
        rep.problems.push_back(path + ": not a skl record" + at);
      }
    }
  }
  TreeSkills skills = r.read_skills(t.get());
  std::set<std::string> ids;
  for (const auto& s : skills.skills)
    if (!ids.insert(s.meta.id).second) rep.problems.push_back("skills/" + s.meta.name + ".json: duplicate id " + s.meta.id + at);
  auto tasks = git::subtree_id(t.get(), "tasks");
  if (tasks) {
    git::Tree tt = git::lookup_tree(r.raw(), *tasks);
    for (size_t i = 0; i < git_tree_entrycount(tt.get()); ++i) {
      const git_tree_entry* e = git_tree_entry_byindex(tt.get(), i);
      std::string path = std::string("tasks/") + git_tree_entry_name(e);
      auto j = format::parse_json(git::read_blob(r.raw(), *git_tree_entry_id(e)), path);
      if (!j) continue;
      auto task = format::task_from_json(*j, path);
      if (task && !skills.by_id(task->skill_id))
        rep.problems.push_back(path + ": $.skill: no skill with id " + task->skill_id + at);
    }
  }
}

// Every commit a working tree could be written from (branches, remote-tracking branches,
// sessions, tags: all refs but the op log and the notes, whose trees are never checked out) is
// checked for unsafe paths. A path shared by many commits (one bad sub-tree) is reported once, at
// the first commit found with it; trees are read once each (TreeChecker).
void check_unsafe_paths(RepoImpl& r, const View& view, FsckReport& rep) {
  git_revwalk* raw = nullptr;
  git::check(git_revwalk_new(&raw, r.raw()), "walking history");
  git::Revwalk walk(raw);
  for (const auto& [name, oid] : view.refs) {
    if (name == "refs/skl/ops" || name.rfind("refs/notes/", 0) == 0) continue;
    auto id = git::parse_oid(oid);
    git_object* o = nullptr;
    if (git_object_lookup(&o, r.raw(), &*id, GIT_OBJECT_ANY) < 0) continue;  // reported by the object walk
    git::Object obj(o);
    git_object* peeled = nullptr;  // an annotated tag counts as its commit
    if (git_object_peel(&peeled, obj.get(), GIT_OBJECT_COMMIT) < 0) continue;
    git_revwalk_push(walk.get(), git_object_id(peeled));
    git_object_free(peeled);
  }
  std::set<std::string> reported;
  git_oid id;
  while (git_revwalk_next(&id, walk.get()) == 0) {
    git_commit* c = nullptr;
    if (git_commit_lookup(&c, r.raw(), &id) < 0) continue;
    git_oid tree = *git_commit_tree_id(c);
    git_commit_free(c);
    if (r.trees().safe(tree)) continue;
    for (const auto& p : r.trees().check(tree))
      if (reported.insert(p.path + "\n" + p.reason).second) rep.problems.push_back(unsafe_path_message(id, p));
  }
}

}  // namespace

Result<FsckReport> fsck(Repo& repo) {
  RepoImpl& r = repo.impl();
  FsckReport rep;
  Walker w{r, rep, {}};
  View view = r.read_view();
  if (auto ops = r.ref_target("refs/skl/ops")) view.refs["refs/skl/ops"] = git::hex(*ops);
  git_revwalk* raw = nullptr;
  git::check(git_revwalk_new(&raw, r.raw()), "walking history");
  git::Revwalk walk(raw);
  for (const auto& [name, oid] : view.refs) {
    auto id = git::parse_oid(oid);
    git_object* o = nullptr;
    if (git_object_lookup(&o, r.raw(), &*id, GIT_OBJECT_ANY) < 0) {
      rep.problems.push_back(name + ": points at missing object " + oid);
      continue;
    }
    bool is_commit = git_object_type(o) == GIT_OBJECT_COMMIT;
    git_object_free(o);
    if (is_commit) git_revwalk_push(walk.get(), &*id);
  }
  git_oid id;
  while (true) {
    int rc = git_revwalk_next(&id, walk.get());
    if (rc == GIT_ITEROVER) break;
    if (rc < 0) {
      rep.problems.push_back("history: " + git::last_error_message());
      break;
    }
    git_commit* c = nullptr;
    if (git_commit_lookup(&c, r.raw(), &id) < 0) {
      rep.problems.push_back("commit " + git::hex(id) + ": " + git::last_error_message());
      continue;
    }
    ++rep.commits;
    w.tree(*git_commit_tree_id(c), git::hex(id).substr(0, 10));
    git_commit_free(c);
  }
  check_unsafe_paths(r, view, rep);
  for (const auto& [name, oid] : view.refs)
    if (name.rfind("refs/heads/", 0) == 0) check_tip_records(r, name, *git::parse_oid(oid), rep);

  // The index must equal one built from history alone.
  std::string fresh_path = r.skl_dir + "fsck-index-" + std::to_string(::getpid()) + ".db";
  {
    Index fresh(r, fresh_path);
    fresh.rebuild();
    std::string want = fresh.dump();
    std::string have;
    try {
      have = r.updated_index().dump();
    } catch (const Fatal&) {
    }
    rep.index_rebuilt = want != have;
  }
  if (rep.index_rebuilt) {
    r.index.reset();
    Index(r).rebuild();
  }
  std::error_code ec;
  for (const char* suffix : {"", "-wal", "-shm", "-journal"}) fs::remove(fresh_path + suffix, ec);
  return rep;
}

Result<IndexStats> rebuild_index(Repo& repo) {
  RepoImpl& r = repo.impl();
  r.index.reset();
  Index idx(r);
  idx.rebuild();
  return IndexStats{idx.path(), idx.commit_count()};
}

Result<std::string> dump_index(Repo& repo) { return repo.impl().updated_index().dump(); }

}  // namespace skl::engine
