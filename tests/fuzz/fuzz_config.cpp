// The repository configuration (skl.json): tolerances and settings every test run of a pulled
// repository reads. Any bytes give a configuration or an Error; one that reads round-trips.
#include "repo_format/records.h"
#include "tests/fuzz/fuzz_support.h"

using namespace skl;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, size_t size) {
  std::string_view text = fuzz::text_of(data, size);
  (void)format::validate_record(format::k_config_path, text);
  auto j = format::parse_json(text, format::k_config_path);
  if (!j) return 0;
  auto config = format::config_from_json(*j, format::k_config_path);
  if (!config) return 0;
  SKL_FUZZ_REQUIRE(config->tolerance_xy_mm > 0 && config->tolerance_z_mm > 0 && config->tolerance_yaw_deg > 0,
                   std::string(text));
  const std::string out = format::canonical(format::to_json(*config));
  auto again = format::parse_json(out, "rewritten");
  SKL_FUZZ_REQUIRE(again, out);
  auto config2 = format::config_from_json(*again, "rewritten");
  SKL_FUZZ_REQUIRE(config2, config2 ? out : config2.error().message + "\n" + out);
  SKL_FUZZ_REQUIRE(format::canonical(format::to_json(*config2)) == out, out);
  return 0;
}
