// What `skl status` reports: branch, skills, merge state and files changed by hand in the working
// tree (which skl never overwrites).
#pragma once

#include <string>
#include <vector>

#include "engine/merge.h"
#include "engine/repo.h"
#include "engine/skills.h"

namespace skl::engine {

struct LocalChange {
  std::string path;
  std::string kind;  // modified | new | deleted
};

struct StatusReport {
  std::string branch;  // empty when detached
  std::string head;    // commit
  std::string head_subject;
  std::vector<SkillSummary> skills;
  MergeState merge;
  std::vector<LocalChange> local_changes;
  std::vector<std::string> problems;  // records at HEAD that do not read
};
Result<StatusReport> status(Repo& repo);

}  // namespace skl::engine
