// Internal to engine/: whole trees checked against repo_format/tree_path.h before skl writes them
// into a working tree or records history that holds them (docs/SECURITY.md, "Pulled
// repositories"). A tree comes from whoever pushed it; one entry named `..`, `.git` or a symbolic
// link would let it write outside the working tree or into git's own directory.
#pragma once

#include <optional>
#include <string>
#include <unordered_map>
#include <utility>
#include <vector>

#include "engine/git.h"

namespace skl::engine {

struct UnsafePath {
  std::string path;    // from the root of the tree, escaped for display (format::display_path)
  std::string reason;  // "'..' leads out of the directory"
};

// Checks every entry of a tree, recursively, with format::tree_entry_problem, and what only a
// whole tree shows: two entries of one name, a sub-tree or file whose object is missing, nesting
// deeper than k_max_depth directories (which also bounds the recursion of everything that reads a
// checked tree). What it learns is kept per tree id, for the life of the checker (objects never
// change), so the trees of a long history, which share most sub-trees, are each read once.
class TreeChecker {
 public:
  static constexpr size_t k_max_depth = 256;     // directories below the root
  static constexpr size_t k_max_problems = 10;   // listed per tree; the rest are counted

  explicit TreeChecker(git_repository* repo) : m_repo(repo) {}

  // The unsafe paths of `tree`, at most `limit`, in tree order; empty when it is safe to write.
  std::vector<UnsafePath> check(const git_oid& tree, size_t limit = k_max_problems);
  // Whether `tree` is safe, without building messages.
  bool safe(const git_oid& tree);

 private:
  struct Known {
    std::vector<std::pair<std::string, std::string>> local;  // entry name (raw) → reason
    std::vector<std::pair<std::string, git_oid>> bad_children;  // sub-trees with problems
    size_t height = 0;        // directories below this one on its deepest path
    bool too_deep = false;    // deeper than k_max_depth (from the root it was checked as)
    std::string deep_path;    // for too_deep: where, for display
    bool problems() const { return too_deep || !local.empty() || !bad_children.empty(); }
  };
  const Known& walk(const git_oid& root);
  void collect(const Known& k, const std::string& prefix, size_t limit, std::vector<UnsafePath>& out) const;

  struct IdHash {
    size_t operator()(const git_oid& id) const {
      size_t h = 0;
      for (size_t i = 0; i < sizeof h; ++i) h = (h << 8) | id.id[i];
      return h;
    }
  };
  struct IdEqual {
    bool operator()(const git_oid& a, const git_oid& b) const { return git_oid_equal(&a, &b); }
  };

  git_repository* m_repo;
  std::unordered_map<git_oid, Known, IdHash, IdEqual> m_known;
};

// A commit whose tree has an unsafe path, and the ref it was reached from.
struct UnsafeCommit {
  git_oid commit{};
  std::string ref;
  UnsafePath first;
};
// The first commit reachable from one of `tips` (ref name → object) but from none of `hide` whose
// tree has an unsafe path; nullopt when there is none. A tag tip is followed to its commit; a tip
// that leads to no commit is skipped.
std::optional<UnsafeCommit> find_unsafe_commit(git_repository* repo, TreeChecker& checker,
                                               const std::vector<std::pair<std::string, git_oid>>& tips,
                                               const std::vector<git_oid>& hide);

// "commit abc1234 has an unsafe path 'x/..': '..' leads out of the directory"; `where` goes after
// the commit ("on branch 'evil'").
std::string unsafe_path_message(const git_oid& commit, const UnsafePath& p, const std::string& where = "");

}  // namespace skl::engine
