// Skill-source checking in C++ (engine/skills.*): the header, docstring and def of a skill file
// from a pulled repository or an LLM answer are found without Python (check_skill_source,
// skill_header, replace_header, rename_def), and skill references (NAME@REV) from the command
// line are read by parse_skill_ref. Input: the first line is the skill name (or NAME@REV), the
// rest the source. Any input gives a value or an Error; a header skill_header finds can replace
// the header of its own source, and the result still has that function's header.
#include "engine/skills.h"
#include "repo_format/json_io.h"
#include "repo_format/records.h"
#include "tests/fuzz/fuzz_support.h"

using namespace skl;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, size_t size) {
  std::string_view text = fuzz::text_of(data, size);
  size_t nl = text.find('\n');
  std::string first(text.substr(0, nl));
  std::string source(nl == std::string_view::npos ? std::string_view() : text.substr(nl + 1));

  (void)format::check_scene_name(first);
  auto ref = engine::parse_skill_ref(first);
  if (!ref) return 0;
  const std::string& name = ref->name;
  SKL_FUZZ_REQUIRE(format::check_skill_name(name).ok(), name);

  auto doc = engine::check_skill_source(name, source, true);
  auto any = engine::check_skill_source(name, source, false);
  if (doc) SKL_FUZZ_REQUIRE(any, name);
  auto header = engine::skill_header(source, name);
  // check_skill_source also refuses bytes that are not UTF-8; skill_header only reads the header.
  SKL_FUZZ_REQUIRE(header.ok() == any.ok() || source.find('\0') != std::string::npos ||
                       format::invalid_utf8_at(source) != std::string_view::npos,
                   name + "\n" + source);
  if (header) {
    SKL_FUZZ_REQUIRE(!header->empty() && header->back() == '\n', *header);
    auto replaced = engine::replace_header(source, name, *header);
    if (replaced) {
      auto again = engine::skill_header(*replaced, name);
      SKL_FUZZ_REQUIRE(again, *replaced);
    }
  }
  std::string renamed = engine::rename_def(source, name, "renamed_by_fuzz");
  if (header) SKL_FUZZ_REQUIRE(engine::skill_header(renamed, "renamed_by_fuzz").ok(), renamed);
  return 0;
}
