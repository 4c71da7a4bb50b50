// Compact scene specs (sim/scene_spec.*): "4 blue blocks, 1 red block, 1 zone", typed by a person
// or sent by the model in a task-setup answer ({"spec": ...}), laid out without an LLM. Any text
// gives a scene or an Error; a scene it lays out is a valid scene record (it is committed with
// the task) and is laid out the same way again from the same seed.
#include "repo_format/records.h"
#include "sim/scene_spec.h"
#include "tests/fuzz/fuzz_support.h"

using namespace skl;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, size_t size) {
  std::string_view text = fuzz::text_of(data, size);
  (void)sim::looks_like_spec(text);
  auto scene = sim::scene_from_spec(text, 42);
  if (!scene) {
    SKL_FUZZ_REQUIRE(!scene.error().message.empty(), std::string(text));
    return 0;
  }
  const std::string out = format::canonical(format::to_json(*scene));
  auto back = format::scene_from_json(format::to_json(*scene), "spec");
  SKL_FUZZ_REQUIRE(back, back ? std::string() : back.error().message + "\n" + out);
  auto again = sim::scene_from_spec(text, 42);
  SKL_FUZZ_REQUIRE(again && format::canonical(format::to_json(*again)) == out, out);
  return 0;
}
