// LLM answer text (prompts/answer.*): the code and JSON skl takes out of a model's answer
// (extract_code, has_fence, extract_json) and the task-setup scene answer (parse_scene_answer:
// a compact spec or a scene record, then the simulator's check that the scene builds). The
// Python side of code answers (the ast split in skl-runtime) is fuzzed by its own tests; this is
// everything C++ does with the model's bytes before and after it. Any text gives a value, an
// Error or a ParsedScene with problems, never a crash.
#include "prompts/answer.h"
#include "tests/fuzz/fuzz_support.h"

using namespace skl;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, size_t size) {
  std::string_view text = fuzz::text_of(data, size);
  std::string code = prompts::extract_code(text);
  SKL_FUZZ_REQUIRE(code.empty() || code.back() == '\n', code);
  bool fenced = prompts::has_fence(text);
  if (!fenced) SKL_FUZZ_REQUIRE(code.empty() == (text.find_first_not_of(" \t\r\n\f\v") == std::string_view::npos), code);
  (void)prompts::extract_json(text);

  prompts::ParsedScene ps = prompts::parse_scene_answer(std::string(text), 7);
  if (ps.ok()) {
    SKL_FUZZ_REQUIRE(!ps.scene.objects.empty(), std::string(text));
    // A scene skl accepts from a model is one it can write as a record and read back.
    auto back = format::scene_from_json(format::to_json(ps.scene), "answer");
    SKL_FUZZ_REQUIRE(back, back ? std::string() : back.error().message);
  } else {
    (void)prompts::scene_reask_message(ps.problems);
  }
  return 0;
}
