// Tasks (SPEC §2, §4): tasks/<id>.json records of accepted behaviour, the regression tests of the
// skill they belong to and the examples retrieval offers. This file reads them at any revision and
// commits the ones written by hand (`skl task add`, `skl task rm`); the teaching loop's accept
// writes them through the same add_task.
#pragma once

#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "engine/repo.h"
#include "engine/skills.h"
#include "repo_format/records.h"

namespace skl::engine {

// A revision resolved to a commit (hex): a commit id or prefix, a branch, HEAD~2; empty = HEAD.
Result<std::string> resolve_commit(Repo& repo, const std::string& rev);

struct TaskEntry {
  format::Task task;
  std::string skill_name;  // the skill with task.skill_id at that revision ("" when it is gone)
  std::string blob;        // id of the task file's blob (a content hash of the record)
};
// Every task at a revision (empty = the current branch tip), sorted by id. Records that fail to
// read are skipped and named in `problems` when given.
Result<std::vector<TaskEntry>> list_tasks(Repo& repo, const std::string& rev = "",
                                          std::vector<std::string>* problems = nullptr);
// One task by id or unique id prefix ("tk-3f2a" or "3f2a").
Result<TaskEntry> find_task(Repo& repo, std::string_view id_or_prefix, const std::string& rev = "");

struct NewTask {
  std::string skill;        // skill name on the current branch
  format::Task task;        // instruction, scene, code, final_scene, checks, seeds, provenance
  std::string message;      // commit body (the user's words), may be empty
  std::string event = "accept";
  std::string expected_tip; // hex: refuse when the branch moved since the rollout (empty: no check)
};
// Commits tasks/<id>.json (a new id when task.id is empty) and marks the skill accepted.
Result<CommitResult> add_task(Repo& repo, NewTask t, std::string* task_id_out = nullptr);
Result<CommitResult> remove_task(Repo& repo, std::string_view id_or_prefix, const std::string& message);

}  // namespace skl::engine
