// skl import cap-options (SPEC §11, docs/IMPORT.md): a cap_options memory folder becomes a skl
// repository whose history is the memory's learning history. Skills and examples are read from
// the folder's code.py files and pickles (the pickles only in a confined child of skl-runtime,
// runtime/python/skl_capread.py); each skill file is converted to one function
// (skl_parsing.cap_convert); each example becomes a task; each skill's versions are the
// `skill_code` of its examples in learning order, one `import` commit per example, ending with its
// current code.py. What is wrong in the data is reported and marked on the task (known_bad),
// and repaired only on request (--repair-stale: stale initial scenes), marked in provenance.
#pragma once

#include <functional>
#include <string>
#include <vector>

#include "engine/repo.h"
#include "repo_format/json_io.h"
#include "repo_format/result.h"

namespace skl::runtime {
class Runtime;
}

namespace skl::engine {

struct CapDefect {
  // unreadable (a pickle or code.py that could not be read: refused, malformed), missing-skill (an
  // example calls a skill the memory does not define), stale-initial, truncated-final, no-final,
  // zone-size (a 6-tuple), no-skill (an example no skill learned and whose code calls none),
  // unconvertible (a skill file the conversion cannot make one function of).
  std::string kind;
  std::string where;   // "example <uuid>" or "skill <name>"
  std::string detail;  // one line
};

struct CapSkillReport {
  std::string name, id;
  int versions = 0;                     // commits that changed its source
  int tasks = 0;
  std::vector<std::string> conversions;  // of its current code.py (skl_parsing.cap_convert)
};

struct CapImportReport {
  std::string repo_dir;                   // with a trailing '/'
  std::string branch = "main";
  int commits = 0;
  std::vector<CapSkillReport> skills;     // in the order they were imported
  std::vector<std::string> primitives;    // core-primitive skills mapped to skl's primitives
  // Skills the examples call that the memory no longer defines, recovered from the git history of
  // the repository the memory folder lies in: "name: from git commit X, deleted in Y". They are
  // imported before their callers and deleted in the last commits.
  std::vector<std::string> recovered;
  // --repair-stale: "example <uuid>: objects a, b start where the recording ends".
  std::vector<std::string> repaired;
  int examples = 0, tasks = 0, known_bad = 0;
  std::vector<CapDefect> defects;
  // Every imported task: the commit that added it (with the skill version it was recorded with).
  struct Task {
    std::string id, example, skill, commit, known_bad;
  };
  std::vector<Task> task_list;
};

format::Json to_json(const CapImportReport& r);

struct CapImportOptions {
  std::string memory_dir;
  std::string repo_dir;  // created: must not exist, or be an empty directory
  // Instead of a new repository: the repository at repo_dir, on this new branch from its current
  // commit (HEAD and the working tree stay where they are). A memory skill whose name the
  // current commit already has is an error, and nothing is written.
  std::string branch;
  // A stale initial scene (a fixed object moved between the initial and the final scene: captured
  // before a re-randomised retry) is repaired: the example is rolled out once from its initial
  // scene with the moved fixed objects where the recording ends, and every object its code did
  // not touch (grasp or move) starts where the recording ends too. Marked in the task's
  // provenance ("repaired"); the task is then not known-bad for it.
  bool repair_stale = false;
  // Progress (stderr in the CLI): "reading 12/77 examples", ...
  std::function<void(const std::string&)> progress;
};

// Imports the memory into a new repository at opts.repo_dir (Repo::init, then one operation with
// all the import commits). A folder that is not a cap_options memory is ErrorKind::invalid and
// creates nothing; defects of single records do not stop the import.
Result<CapImportReport> import_cap_options(const CapImportOptions& opts, runtime::Runtime& rt, const OpContext& ctx);

}  // namespace skl::engine
