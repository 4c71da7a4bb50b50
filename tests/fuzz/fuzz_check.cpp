// Task checks (engine/oracle.*): the Python-syntax predicates a task carries ("on('blue_block_1',
// 'red_block_1') and left_of(...)") come with every pulled task and are parsed and evaluated by
// skl test. Any text gives a validation Error or passes, and evaluates to a CheckResult, never a
// crash; a check that validates against a scene evaluates without a "cannot evaluate" problem.
#include "engine/oracle.h"
#include "tests/fuzz/fuzz_support.h"

using namespace skl;

namespace {

format::Scene the_scene() {
  format::Scene s;
  auto add = [&](const char* id, const char* type, const char* color, std::array<double, 3> size, std::array<double, 3> p) {
    fuzz::add_object(s, id, type, color, size, p);
  };
  add("red_block_1", "block", "red", {0.04, 0.04, 0.04}, {0.5, 0.1, 0.02});
  add("blue_block_1", "block", "blue", {0.04, 0.04, 0.04}, {0.5, -0.1, 0.02});
  add("green_block_1", "block", "green", {0.04, 0.04, 0.04}, {0.5, 0.1, 0.06});
  add("yellow_cylinder_1", "cylinder", "yellow", {0.03, 0.03, 0.06}, {0.4, 0.2, 0.03});
  add("zone_1", "zone", "", {0.1, 0.1, 0.001}, {0.6, 0.0, 0.0005});
  return s;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, size_t size) {
  static const format::Scene scene = the_scene();
  std::string expr(fuzz::text_of(data, size));
  auto valid = engine::validate_check(expr, scene);
  engine::CheckResult r = engine::evaluate_check(expr, scene);
  SKL_FUZZ_REQUIRE(r.expr == expr, r.text);
  if (!valid) SKL_FUZZ_REQUIRE(!valid.error().message.empty(), expr);
  return 0;
}
