// The regression-test oracle of `skl test` (SPEC §9.2): did a rollout do what its task asked?
//
// Two ways to judge a final scene, both plain C++ over format::Scene (no simulator, no Python):
//  * explicit checks: Python-syntax boolean expressions stored in the task ("on('blue_block_1',
//    'red_block_1') and left_of('green', 'red block')"), parsed and evaluated here;
//  * otherwise a match of the final scene against the recorded one, object by object, within
//    tolerances and modulo the symmetry of each object's footprint.
// Objects that moved although the code never grasped them are reported as collateral.
//
// Frame W: metres, z up, x from the back (0.25) to the front (0.75) of the workspace, y from left
// (-0.5) to right (0.5), table top at z ≈ 0.
//
// Check language (a small, typed subset of Python expressions):
//   expr   := expr 'or' expr | expr 'and' expr | 'not' expr | sum [cmp sum]   cmp: < <= > >= == !=
//   sum    := sum ('+'|'-') term | term        term := term ('*'|'/') unary | unary
//   unary  := ('-'|'+') unary | NUMBER | 'string' | "string" | True | False
//           | NAME '(' [args] ')' | '(' expr ')' | '(' expr ',' ... ')' | '[' expr, ... ']'
//   args   := positional arguments, then NAME=expr keyword arguments
// Functions (objects are an id, a description such as "blue block", "the green cylinder" or "red"
// that matches exactly one object, or obj(id=..., color=..., type=...)):
//   on(a, b)  stacked([bottom, ..., top])  in_zone(a, zone)  near(a, point, tol=0.01)
//   grid([a, b, ...], rows, cols, tol=0.02): rows × cols cells, one object each, either way round
//   left_of / right_of / in_front_of / behind(a, b, margin=0)  upright(a, tol_deg=10)
//   distance(a, b) [m]  x(a) y(a) z(a) [m]  yaw(a) [degrees]  abs(v)  obj(id=, color=, type=)
// and, or and not take true/false values only, and a check must be true or false: a typed subset
// is stricter than Python, so a typo such as `x('a') and 0.5` is an error instead of always true.
#pragma once

#include <string>
#include <vector>

#include "repo_format/records.h"
#include "repo_format/result.h"

namespace skl::engine {

// Part of the test cache key (SPEC §9.4): bump it whenever a verdict could change.
inline constexpr const char* k_oracle_version = "oracle-2";  // 2: grid()

// The final-scene match and collateral thresholds (skl.json's tolerances).
struct Tolerances {
  double xy_mm = 10;          // centre distance in x-y
  double z_mm = 5;            // centre height: the same support layer; also on()'s contact gap
  double yaw_deg = 5;         // modulo the footprint's symmetry
  double collateral_mm = 10;  // an ungrasped object that moved more than this is collateral
};

// One expected object of a final-scene match.
struct ObjectDiagnostic {
  std::string id;            // the expected object
  std::string matched;       // the actual object it was matched to; empty when none matched
  double xy_error_mm = 0;    // x-y distance of the centres, ≥ 0
  double z_error_mm = 0;     // actual − expected centre height
  double yaw_error_deg = 0;  // ≥ 0, modulo the footprint's symmetry (0 for an upright cylinder)
  bool ok = true;
  std::string text;  // "blue_block_1: 31.2 mm from its expected place (x +30.0 mm, y +8.4 mm), yaw 2.0°"
};

// One evaluated check.
struct CheckResult {
  std::string expr;
  bool ok = false;
  std::string text;  // why it is true or false, with numbers; or the problem that stopped it
};

struct Verdict {
  bool pass = false;
  std::string reason;                     // one line for a failure: the first failing check or the worst object
  std::vector<ObjectDiagnostic> objects;  // final-scene match (empty when checks were used)
  std::vector<CheckResult> checks;
  std::vector<std::string> collateral;  // "pushed green_block_1 23 mm but it was never grasped"
  std::vector<std::string> simulator;   // the simulator's account: protective stops, warnings
};

// Matches the final scene against the expected one. Objects are matched by id; an expected object
// whose id is not in `actual` is matched to a leftover actual object of the same type, colour and
// size (within 1 mm) by an assignment that minimises the total x-y distance. Zones are fixed and
// skipped. Each matched object must be within tol.xy_mm in x-y, tol.z_mm in z, upright when it is
// expected upright, and within tol.yaw_deg in yaw modulo its footprint's symmetry.
Verdict match_final_scene(const format::Scene& expected, const format::Scene& actual, const Tolerances& tol);

// Checks a check's syntax, functions, arguments and objects against `scene` (every branch, not
// only the ones evaluation would reach). Error::invalid names the column and, for an unknown name,
// the nearest known one.
Status validate_check(const std::string& expr, const format::Scene& scene);

// Evaluates a check over the final scene. Never throws: a check that cannot be evaluated (bad
// syntax, an object missing from the scene) is ok=false with the problem as its text. on() and
// stacked() accept a gap of up to tol.z_mm between an object's bottom and its support's top.
CheckResult evaluate_check(const std::string& expr, const format::Scene& final_scene, const Tolerances& tol = {});

// The objects of `initial` that are not in `grasped` and moved more than threshold_mm (centre,
// 3-D) by `final_scene`, or vanished from it, one line each. Zones are skipped.
std::vector<std::string> collateral(const format::Scene& initial, const format::Scene& final_scene,
                                    const std::vector<std::string>& grasped, double threshold_mm);

// The verdict of a rollout: with checks, all of them must hold; without, the final scene must
// match `expected` (no checks and no expected scene is a failure saying so). Collateral is always
// reported and does not by itself fail.
Verdict judge(const std::vector<std::string>& checks, const format::Scene* expected, const format::Scene& initial,
              const format::Scene& final_scene, const std::vector<std::string>& grasped, const Tolerances& tol);

}  // namespace skl::engine
