// Parsing LLM answers (SPEC §7): code out of the answer's text, validated with the runtime's ast
// helpers (runtime/python/skl_parsing.py) into one function of the expected name plus flat task
// code; precise problems when it is malformed, and the one automatic re-ask that names them.
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <string_view>
#include <vector>

#include "repo_format/json_io.h"
#include "repo_format/records.h"
#include "repo_format/result.h"

namespace skl::runtime {
class Runtime;
}

namespace skl::prompts {

// The code of an answer. The rule:
// - Fenced blocks are found line by line: a line of three or more ``` or ~~~ (any indentation,
//   as inside a list item) with an optional info string opens a block; a line of at least as many
//   of the same character closes it; an unclosed block runs to the end (a truncated answer). The
//   opening line's indentation is removed from the block's lines.
// - The blocks whose info string's first word is python, py or python3 (any case) are taken; when
//   there are none, the blocks without an info string; blocks of other languages (json, text,
//   bash, output…) never. The blocks taken are joined in order with one blank line between them
//   (LLMs often put the function and the task code in separate blocks).
// - No fenced block at all: the whole text is the code (a bare answer). Fenced blocks only in
//   other languages: no code ("").
// The result ends with one newline unless it is empty.
std::string extract_code(std::string_view text);

// Whether the text has a fenced block (of any language).
bool has_fence(std::string_view text);

// The JSON value of an answer (hint parsing, task setup): the first ```json block, else the first
// block without an info string, else the whole text; a top-level {...} inside prose is found too.
// ErrorKind::invalid with the parser's message when it is not JSON.
Result<format::Json> extract_json(std::string_view text);

struct Problem {
  int line = 0, column = 0;  // in the extracted code; 0 when not about one place
  std::string message;       // what is wrong: "line 7: defines another function 'helper'; …"
  std::string fix;           // what to do instead, for the re-ask (may be empty)
};
using Problems = std::vector<Problem>;

struct ParsedAnswer {
  std::string answer;            // the answer's text the code came from
  std::string code;              // the extracted code, as validated
  std::string function_source;   // the expected function, exactly as written; empty for flat code
  std::string task_code;         // everything else, in order
  std::vector<std::string> calls;  // names the code calls (skills and primitives), sorted
  Problems problems;             // empty: the answer is usable
  std::string reask;             // the re-ask message sent before this answer (empty: none)
  Problems first_problems;       // the problems of the answer that was re-asked

  bool ok() const { return problems.empty(); }
};

// Validates an answer with Runtime::parse("split", code, expected_function). expected_function
// empty: the answer must be flat task code (no def). Otherwise: exactly one def, of that name, and
// task code after it that calls it. Problems found: no code; a syntax error (line, column, the
// line's text); no def of the expected name; another function; a class; an import outside the
// allowed set; task code missing or not calling the function; a def in flat task code.
// An Error only when the runtime itself fails (ErrorKind::environment); a malformed answer is a
// ParsedAnswer with problems.
Result<ParsedAnswer> parse_answer(runtime::Runtime& rt, const std::string& answer, const std::string& expected_function);

// The text of the automatic re-ask: every problem with its fix, then the shape of the answer
// wanted. Sent as a user message after the assistant's malformed answer.
std::string reask_message(const Problems& problems);

// One problem per line, for an error message to people.
std::string describe(const Problems& problems);

// Parses `answer`; if malformed, calls ask_again(reask_message(problems)) once and parses that
// answer. Returns the first usable ParsedAnswer (with reask and first_problems set when a re-ask
// was needed); ErrorKind::failed naming both answers' problems when the second is malformed too;
// ask_again's own error as it is.
Result<ParsedAnswer> parse_with_one_reask(runtime::Runtime& rt, const std::string& answer,
                                          const std::string& expected_function,
                                          const std::function<Result<std::string>(const std::string& reask)>& ask_again);

// ---- Header answers (header generation and refinement) -----------------------------------------

struct ParsedHeader {
  std::string answer, code;
  std::string name;       // the function's name
  std::string signature;  // "place(a, b, gap=0.005)"
  std::string docstring;  // cleaned (inspect.cleandoc)
  std::string header;     // the def line(s) and the docstring as written, ending in a newline
  Problems problems;
  std::string reask;
  Problems first_problems;

  bool ok() const { return problems.empty(); }
};

// Validates a header answer with Runtime::parse("header", code): exactly one function, with a
// docstring, named expected_name when that is not empty, no disallowed import. The body is ignored
// (the header is what is kept).
Result<ParsedHeader> parse_header_answer(runtime::Runtime& rt, const std::string& answer,
                                         const std::string& expected_name = "");

Result<ParsedHeader> parse_header_with_one_reask(
    runtime::Runtime& rt, const std::string& answer, const std::string& expected_name,
    const std::function<Result<std::string>(const std::string& reask)>& ask_again);

// ---- Scene answers (task setup) ----------------------------------------------------------------

struct ParsedScene {
  std::string answer;
  format::Scene scene;    // the scene, validated
  std::string spec;       // the compact spec it came from, when the answer was {"spec": …}
  Problems problems;
  std::string reask;
  Problems first_problems;

  bool ok() const { return problems.empty(); }
};

// Validates a task_setup answer: one JSON value (extract_json) that is either {"spec": "…"}, a
// compact spec sim::scene_from_spec lays out with `seed`, or a scene record ({"objects": […]},
// format_version 1 when missing) read by format::scene_from_json; either way the scene must
// build in the simulator (sim::World::create: sizes, quaternions, types). A malformed answer is
// a ParsedScene with problems, never an Error.
ParsedScene parse_scene_answer(const std::string& answer, std::uint64_t seed);

// The re-ask for a scene answer: the problems, then the shape wanted (one fenced JSON block).
std::string scene_reask_message(const Problems& problems);

// parse_scene_answer with one re-ask (as parse_with_one_reask): ErrorKind::failed naming both
// answers' problems when the second is malformed too; ask_again's own error as it is.
Result<ParsedScene> parse_scene_with_one_reask(const std::string& answer, std::uint64_t seed,
                                               const std::function<Result<std::string>(const std::string& reask)>& ask_again);

}  // namespace skl::prompts
