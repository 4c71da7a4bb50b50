// Branches and merges (SPEC §3 `skl branch | switch | merge`). A merge that changes the same
// skill on both sides stops, lists the skills, and changes no ref until every one is resolved
// with `skl edit` and `skl merge --continue`, or the merge is abandoned with `skl merge --abort`.
#pragma once

#include <string>
#include <vector>

#include "engine/repo.h"
#include "engine/skills.h"

namespace skl::engine {

struct BranchInfo {
  std::string name;
  std::string commit;
  std::string subject;
  bool current = false;
};
Result<std::vector<BranchInfo>> list_branches(Repo& repo);
// Creates NAME at `start` (a revision; default HEAD).
Result<BranchInfo> create_branch(Repo& repo, const std::string& name, const std::string& start);
Status delete_branch(Repo& repo, const std::string& name, bool force);
// Checks the branch out (the working tree follows; files with local changes are kept).
Result<BranchInfo> switch_branch(Repo& repo, const std::string& name, bool create);
// Validates a branch name as git does (check-ref-format), with a git-style error.
Status check_branch_name(const std::string& name);

struct MergeConflict {
  std::string skill;   // skill name (ours), or the path for a non-skill file
  std::string reason;  // "changed on both sides", "removed here, changed there" …
  bool resolved = false;
};

struct MergeResult {
  enum class Outcome { up_to_date, fast_forward, merged, conflicts } outcome = Outcome::up_to_date;
  std::string commit;  // new tip (fast_forward, merged)
  std::string theirs;  // the commit merged
  std::vector<MergeConflict> conflicts;
  std::vector<std::string> changed_skills;  // skills the merge brought in
};

// Merges `rev` (a branch, remote-tracking branch or commit) into the current branch.
Result<MergeResult> merge(Repo& repo, const std::string& rev, const std::string& message, bool no_ff = false);
Result<MergeResult> merge_continue(Repo& repo, const std::string& message);
Status merge_abort(Repo& repo);

struct MergeState {
  bool in_progress = false;
  std::string theirs, theirs_label, ours;
  std::vector<MergeConflict> conflicts;
};
MergeState merge_state(Repo& repo);
// Records a resolution of a conflicting skill (called by edit_skill during a merge).
Result<CommitResult> resolve_conflict(Repo& repo, const std::string& name, const std::string& source);
// The text to start resolving a conflict from: the skill with conflict markers.
Result<std::string> conflict_text(Repo& repo, const std::string& name);

}  // namespace skl::engine
