// The runtime's result parser (runtime::result_from_json): the rollout child writes its result
// on a channel the code under test can also write to, so every byte of it is hostile. Any JSON
// gives a result or an Error; a result that reads names only the scene's objects, keeps the
// scene's shapes, and holds finite numbers.
#include <cmath>

#include "runtime/runtime.h"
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
  add("zone_1", "zone", "", {0.1, 0.1, 0.001}, {0.6, 0.0, 0.0005});
  return s;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, size_t size) {
  static const format::Scene scene = the_scene();
  std::string_view text = fuzz::text_of(data, size);
  // As interpret() in runtime.cpp reads the channel: no exceptions, a discarded value on bad JSON.
  format::Json j = format::Json::parse(text.begin(), text.end(), nullptr, false);
  if (j.is_discarded()) return 0;
  auto r = runtime::result_from_json(j, scene);
  if (!r) return 0;
  SKL_FUZZ_REQUIRE(r->final_scene.objects.size() == scene.objects.size(), j.dump());
  for (size_t i = 0; i < scene.objects.size(); ++i) {
    const auto& a = scene.objects[i];
    const auto& b = r->final_scene.objects[i];
    SKL_FUZZ_REQUIRE(a.id == b.id && a.type == b.type && a.size == b.size, j.dump());
    for (double c : b.position) SKL_FUZZ_REQUIRE(std::isfinite(c), j.dump());
  }
  for (const auto& g : r->grasped)
    SKL_FUZZ_REQUIRE(g == "red_block_1" || g == "blue_block_1" || g == "zone_1", g);
  SKL_FUZZ_REQUIRE(std::isfinite(r->sim_time) && r->sim_time >= 0, j.dump());
  if (r->trajectory)
    for (const auto& f : r->trajectory->frames) {
      SKL_FUZZ_REQUIRE(f.objects.size() == scene.objects.size(), j.dump());
      SKL_FUZZ_REQUIRE(f.held >= -1 && f.held < static_cast<int>(scene.objects.size()), j.dump());
    }
  return 0;
}
