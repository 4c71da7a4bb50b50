// Scene records (scenes/<name>.json, and the scene inside every task): what fsck, pull and merge
// read from a pulled repository. Any bytes give a record or an Error, never a crash or an escaped
// exception; a scene that reads writes back canonically and reads back the same.
#include "repo_format/records.h"
#include "tests/fuzz/fuzz_support.h"

using namespace skl;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, size_t size) {
  std::string_view text = fuzz::text_of(data, size);
  (void)format::validate_record("scenes/fuzz.json", text);
  auto j = format::parse_json(text, "scenes/fuzz.json");
  if (!j) return 0;
  auto scene = format::scene_from_json(*j, "scenes/fuzz.json");
  if (!scene) return 0;
  const std::string out = format::canonical(format::to_json(*scene));
  auto again = format::parse_json(out, "rewritten");
  SKL_FUZZ_REQUIRE(again, out);
  auto scene2 = format::scene_from_json(*again, "rewritten");
  SKL_FUZZ_REQUIRE(scene2, scene2 ? out : scene2.error().message + "\n" + out);
  SKL_FUZZ_REQUIRE(format::canonical(format::to_json(*scene2)) == out, out);
  return 0;
}
