// Internal to engine/: the repository state shared by the operation files, and the write path
// every ref-moving operation goes through (lock → reconcile op log → change refs → record the
// operation → update the index → update the working tree).
#pragma once

#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "engine/git.h"
#include "engine/repo.h"
#include "engine/tree_check.h"
#include "repo_format/message.h"
#include "repo_format/records.h"

namespace skl::engine {

class Index;

// A file change inside a commit: content to write, or nullopt to delete.
struct FileEdit {
  std::string path;
  std::optional<std::string> content;
};

// Refs and HEAD as one value: what an operation changes and what undo restores.
struct View {
  std::map<std::string, std::string> refs;  // full ref name → commit hex (all refs but refs/skl/ops)
  std::string head;                         // symbolic target of HEAD ("refs/heads/main") or a hex id
  bool operator==(const View&) const = default;
};

// The skills of one tree, read eagerly (a library has tens to hundreds of skills).
struct SkillFile {
  format::SkillMeta meta;
  std::string source;
  git_oid source_blob{};
  git_oid meta_blob{};
};
struct TreeSkills {
  std::vector<SkillFile> skills;  // sorted by name
  std::vector<std::string> problems;  // records that failed to read ("skills/x.json: $.id: …")
  const SkillFile* by_name(std::string_view name) const;
  const SkillFile* by_id(std::string_view id) const;
};

class Writer;

struct RepoImpl {
  git::Repository repo;
  std::string workdir;  // trailing '/'
  std::string git_dir;  // trailing '/'
  std::string skl_dir;  // git_dir + "skl/"
  OpContext ctx;
  std::vector<Warning> warnings;
  std::unique_ptr<Index> index;  // opened lazily by index()
  std::unique_ptr<TreeChecker> tree_checker;  // made by trees(); remembers the trees it checked

  ~RepoImpl();

  git_repository* raw() const { return repo.get(); }
  void warn(std::string message, std::string hint = {}) { warnings.push_back({std::move(message), std::move(hint)}); }

  // HEAD's branch ref ("refs/heads/main"); an error when detached.
  Result<std::string> head_branch_ref() const;
  // The commit HEAD points at (nullopt on an unborn branch).
  std::optional<git_oid> head_commit() const;
  std::optional<git_oid> ref_target(const std::string& name) const;

  View read_view() const;
  TreeSkills read_skills(const git_tree* tree) const;

  git::Signature signature() const;

  // The index, brought up to date with the refs (rebuilt when stale or unreadable).
  Index& updated_index();

  // Runs `fn` as one operation under the writer lock. `fn` moves refs through the Writer; after it
  // succeeds the operation is recorded in the op log (refs/skl/ops), the index is updated and the
  // working tree follows HEAD. `kind` and `description` go into the op record; `description` and
  // `undoes` are read only after `fn` returned, so the body may fill them in (undo learns which
  // operation it reverses only under the lock).
  Status write_op(const std::string& kind, const std::string& description, const std::function<Status(Writer&)>& fn,
                  const std::string& undoes = {});
  // The op log part of write_op, exposed for undo/redo.
  Status record_op(const std::string& kind, const std::string& description, const View& before, const View& after,
                   const std::string& target_op);
  // Records a "reconcile" operation when the refs differ from what the last operation left.
  Status reconcile_op_log(const View& current);

  // The tree checker of this repository (engine/tree_check.h), kept for the life of the handle.
  TreeChecker& trees();
  // An invalid error naming the first unsafe path of `commit`'s tree (tree_check.h): checked
  // before a branch or HEAD is pointed at a commit, so the working tree never follows one.
  Status check_checkout(const git_oid& commit);

  // Brings the working tree from whatever it holds to `target` tree (see workdir.cpp). A target
  // tree with an unsafe path is not written at all (a warning says so), and nothing is written
  // through a symbolic link that is in the working tree.
  void sync_workdir(const std::optional<git_oid>& old_head_tree, const git_oid& target_tree);
  // Tree the working tree was last synchronised to, if recorded.
  std::optional<git_oid> recorded_workdir_tree() const;
};

// Handed to the body of a write operation; holds the writer lock.
class Writer {
 public:
  Writer(RepoImpl& r, std::string branch_ref, std::optional<git_oid> tip);

  RepoImpl& repo() { return m_r; }
  const std::string& branch_ref() const { return m_branch_ref; }
  const std::optional<git_oid>& tip() const { return m_tip; }
  git::Commit tip_commit() const;
  git::Tree tip_tree() const;

  // Writes the edited tree (on the branch tip), the commit and moves the branch by compare-and-swap.
  // `extra_parents` follow the tip (a merge). Returns the new commit.
  Result<git_oid> commit(const std::vector<FileEdit>& edits, const format::CommitMessage& message,
                         const std::vector<git_oid>& extra_parents = {}, const git_tree* base_tree = nullptr);
  // Commits an already written tree.
  Result<git_oid> commit_tree(const git_oid& tree, const format::CommitMessage& message,
                              const std::vector<git_oid>& extra_parents = {});

  // Moves (or creates, or with nullopt deletes) any ref by compare-and-swap against `expected`.
  Status set_ref(const std::string& name, const std::optional<git_oid>& target, const std::optional<git_oid>& expected,
                 const std::string& log_message);
  // Points HEAD at a branch ref.
  Status set_head(const std::string& branch_ref);

 private:
  RepoImpl& m_r;
  std::string m_branch_ref;
  std::optional<git_oid> m_tip;
};

// Builds a new tree from `base` (may be null) with the edits applied.
git_oid build_tree(git_repository* repo, const git_tree* base, const std::vector<FileEdit>& edits);

std::string now_rfc3339();

// The first non-blank line of `s`, trailing blanks dropped, cut to `max` characters with "...":
// commit subjects made from the user's words (defined in skills.cpp).
std::string first_line(const std::string& s, size_t max = 72);

}  // namespace skl::engine
