// Skill records (skills/<name>.json): id, name, status, read for every skill of a pulled
// repository. Any bytes give a record or an Error; a record that reads round-trips, and its name
// is one check_skill_name accepts (it becomes a file name and a Python identifier).
#include "repo_format/records.h"
#include "tests/fuzz/fuzz_support.h"

using namespace skl;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, size_t size) {
  std::string_view text = fuzz::text_of(data, size);
  (void)format::validate_record("skills/place.json", text);
  auto j = format::parse_json(text, "skills/place.json");
  if (!j) return 0;
  auto meta = format::skill_meta_from_json(*j, "skills/place.json");
  if (!meta) return 0;
  SKL_FUZZ_REQUIRE(format::check_skill_name(meta->name).ok(), meta->name);
  SKL_FUZZ_REQUIRE(format::is_skill_id(meta->id), meta->id);
  const std::string out = format::canonical(format::to_json(*meta));
  auto again = format::parse_json(out, "rewritten");
  SKL_FUZZ_REQUIRE(again, out);
  auto meta2 = format::skill_meta_from_json(*again, "rewritten");
  SKL_FUZZ_REQUIRE(meta2, meta2 ? out : meta2.error().message + "\n" + out);
  SKL_FUZZ_REQUIRE(format::canonical(format::to_json(*meta2)) == out, out);
  return 0;
}
