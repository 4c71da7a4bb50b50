// Task records (tasks/<id>.json): instruction, scenes, code, checks, seeds, provenance, read by
// fsck, pull, merge and skl test from a pulled repository. Any bytes give a task or an Error; a
// task that reads writes back canonically and reads back the same.
#include "repo_format/records.h"
#include "tests/fuzz/fuzz_support.h"

using namespace skl;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, size_t size) {
  std::string_view text = fuzz::text_of(data, size);
  (void)format::validate_record("tasks/tk-0123456789abcdef.json", text);
  auto j = format::parse_json(text, "tasks/fuzz.json");
  if (!j) return 0;
  auto task = format::task_from_json(*j, "tasks/fuzz.json");
  if (!task) return 0;
  const std::string out = format::canonical(format::to_json(*task));
  auto again = format::parse_json(out, "rewritten");
  SKL_FUZZ_REQUIRE(again, out);
  auto task2 = format::task_from_json(*again, "rewritten");
  SKL_FUZZ_REQUIRE(task2, task2 ? out : task2.error().message + "\n" + out);
  SKL_FUZZ_REQUIRE(format::canonical(format::to_json(*task2)) == out, out);
  return 0;
}
