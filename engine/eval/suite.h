// Evaluation suites (issue 16, repo_format/FORMAT.md "Evaluation suites"): a folder of JSON cases,
// each an instruction, a scene (a compact spec laid out per seed, or a scene record), seeds and
// checks in the oracle's predicate language. Read strictly, like every record: a bad case file is
// an error naming the file and the JSON path, and nothing runs. Suites shipped with skl
// (suites/<name>/ in the source tree) are compiled into the binary.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "engine/oracle.h"
#include "repo_format/records.h"
#include "repo_format/result.h"

namespace skl::engine {

struct EvalCase {
  std::string id, kind, instruction;
  std::string spec;                   // a compact scene spec, laid out from each seed, or
  std::optional<format::Scene> scene;  // a fixed scene
  std::vector<std::uint64_t> seeds;
  std::vector<std::string> checks;
  Tolerances tol;                     // the oracle's defaults unless the case sets some
  int primitives = 0;                 // put_first_on_second calls of its reference solution (0: not given)
  std::string file;                   // "<suite>/<id>.json"
};

struct Suite {
  std::string name;    // the folder's name
  std::string origin;  // the folder's path, or "built-in"
  std::string hash;    // SHA-256 of the case files' names and bytes, in name order
  std::vector<EvalCase> cases;  // by id
};

// SUITE: a folder holding case files (<id>.json; other files are ignored), or the name of a suite
// shipped with skl when no such folder exists. Files are read as untrusted (no links, regular,
// at most 1 MB each, at most 1000 cases). Every check is validated against every seed's scene.
Result<Suite> load_suite(const std::string& suite);
// The names of the suites shipped with skl.
std::vector<std::string> builtin_suites();
// The case's scene for a seed: its fixed scene, or its spec laid out from the seed.
Result<format::Scene> case_scene(const EvalCase& c, std::uint64_t seed);

}  // namespace skl::engine
