#include "prompts/answer.h"

#include <algorithm>
#include <cctype>
#include <regex>

#include "runtime/runtime.h"
#include "sim/scene_spec.h"
#include "sim/world.h"

namespace skl::prompts {
namespace {

// ---- Fenced blocks -----------------------------------------------------------------------------

struct Block {
  std::string lang;  // the info string's first word, lowercased; "" for none
  std::string body;
};

std::vector<std::string_view> split_lines(std::string_view text) {
  std::vector<std::string_view> lines;
  size_t pos = 0;
  while (pos <= text.size()) {
    size_t nl = text.find('\n', pos);
    std::string_view line = text.substr(pos, nl == std::string_view::npos ? std::string_view::npos : nl - pos);
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    lines.push_back(line);
    if (nl == std::string_view::npos) break;
    pos = nl + 1;
  }
  return lines;
}

std::string_view trim(std::string_view s) {
  while (!s.empty() && std::isspace(static_cast<unsigned char>(s.front()))) s.remove_prefix(1);
  while (!s.empty() && std::isspace(static_cast<unsigned char>(s.back()))) s.remove_suffix(1);
  return s;
}

std::string lower(std::string_view s) {
  std::string out(s);
  for (char& c : out) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return out;
}

// A fence line: indentation, then three or more of one fence character. Returns the run's length.
size_t fence_run(std::string_view line, size_t& indent, char& ch) {
  indent = 0;
  while (indent < line.size() && (line[indent] == ' ' || line[indent] == '\t')) ++indent;
  if (indent >= line.size() || (line[indent] != '`' && line[indent] != '~')) return 0;
  ch = line[indent];
  size_t n = 0;
  while (indent + n < line.size() && line[indent + n] == ch) ++n;
  return n >= 3 ? n : 0;
}

std::vector<Block> fenced_blocks(std::string_view text) {
  std::vector<Block> blocks;
  auto lines = split_lines(text);
  for (size_t i = 0; i < lines.size(); ++i) {
    size_t indent = 0;
    char ch = 0;
    size_t run = fence_run(lines[i], indent, ch);
    if (!run) continue;
    std::string_view info = trim(lines[i].substr(indent + run));
    if (ch == '`' && info.find('`') != std::string_view::npos) continue;  // inline ```code```, not a fence
    Block b;
    b.lang = lower(info.substr(0, std::min(info.size(), info.find_first_of(" \t{"))));
    size_t j = i + 1;
    for (; j < lines.size(); ++j) {
      size_t ind2 = 0;
      char ch2 = 0;
      size_t run2 = fence_run(lines[j], ind2, ch2);
      if (run2 >= run && ch2 == ch && trim(lines[j].substr(ind2 + run2)).empty()) break;
      std::string_view l = lines[j];
      size_t strip = 0;
      while (strip < indent && strip < l.size() && (l[strip] == ' ' || l[strip] == '\t')) ++strip;
      b.body += l.substr(strip);
      b.body += '\n';
    }
    blocks.push_back(std::move(b));
    i = j;  // past the closing fence (or the end)
  }
  return blocks;
}

bool is_python(const std::string& lang) { return lang == "python" || lang == "py" || lang == "python3"; }

std::string strip_blank_edges(std::string_view s) {
  // Leading blank lines and trailing whitespace go; the first line's indentation stays.
  size_t b = 0;
  while (true) {
    size_t nl = s.find('\n', b);
    if (nl == std::string_view::npos || !trim(s.substr(b, nl - b)).empty()) break;
    b = nl + 1;
  }
  s.remove_prefix(std::min(b, s.size()));
  while (!s.empty() && std::isspace(static_cast<unsigned char>(s.back()))) s.remove_suffix(1);
  return s.empty() ? std::string() : std::string(s) + "\n";
}

// ---- Problems ----------------------------------------------------------------------------------

std::string capitalized(std::string s) {
  if (!s.empty()) s[0] = static_cast<char>(std::toupper(static_cast<unsigned char>(s[0])));
  return s;
}

Problem syntax_problem(const format::Json& e, bool fenced) {
  Problem p;
  p.line = e.value("line", 0);
  p.column = e.value("column", 0);
  std::string type = e.value("type", std::string("SyntaxError"));
  std::string where = p.line ? "line " + std::to_string(p.line) + (p.column ? ", column " + std::to_string(p.column) : "") + ": " : "";
  std::string text(trim(e.value("text", std::string())));
  p.message = where + (type == "SyntaxError" ? "syntax error" : type) + ": " + e.value("message", std::string()) +
              (text.empty() ? "" : " (`" + text + "`)");
  p.fix = fenced ? "Answer with code that is valid Python 3 on its own."
                 : "Put the code, and only the code, in one ```python fenced block; any explanation goes outside it.";
  return p;
}

std::string quoted_name(const std::string& message) {
  static const std::regex k_quoted("'([A-Za-z_][A-Za-z0-9_]*)'");
  std::smatch m;
  return std::regex_search(message, m, k_quoted) ? m[1].str() : "";
}

int line_of(const std::string& code, const std::string& part) {
  size_t at = code.find(part);
  if (part.empty() || at == std::string::npos) return 0;
  return 1 + static_cast<int>(std::count(code.begin(), code.begin() + static_cast<std::ptrdiff_t>(at), '\n'));
}

// A problem from skl_parsing.py ({line, message}), with the fix the re-ask suggests.
Problem helper_problem(const format::Json& j, const std::string& expected) {
  Problem p;
  p.line = j.value("line", 0);
  p.message = j.value("message", std::string());
  const std::string& m = p.message;
  if (m.find("import of") != std::string::npos) {
    p.fix = "Remove the import: the primitives, the types, np and itertools are already defined.";
  } else if (m.find("defines class") != std::string::npos) {
    p.fix = "Do without the class: use plain values (tuples, dicts, lists)" +
            (expected.empty() ? std::string(".") : " inside '" + expected + "'.");
  } else if (m.find("another function") != std::string::npos) {
    p.fix = "Put everything in '" + expected + "' (a helper can be a def nested inside it) and call '" + expected +
            "' from the task code.";
  } else if (m.find("no definition of") != std::string::npos) {
    p.fix = "Write the function '" + expected + "' with exactly that name: it is the skill being taught.";
  }
  return p;
}

Problem flat_def_problem(int line, const std::string& name) {
  Problem p;
  p.line = line;
  p.message = (line ? "line " + std::to_string(line) + ": " : std::string()) + "defines a function '" + name +
              "'; task code must be flat";
  p.fix = "Write the steps as plain top-level code without def, calling the skills you were given "
          "(they are already defined).";
  return p;
}

Problem no_code_problem(bool fenced) {
  Problem p;
  p.message = fenced ? "the answer has no Python code block (only blocks of other languages)" : "the answer holds no code";
  p.fix = "Answer with the code in one ```python fenced block.";
  return p;
}

template <class Parsed, class Parse>
Result<Parsed> with_one_reask(const std::string& answer, Parse parse,
                              const std::function<Result<std::string>(const std::string& reask)>& ask_again) {
  SKL_TRY(Parsed first, parse(answer));
  if (first.ok()) return first;
  std::string reask = reask_message(first.problems);
  SKL_TRY(std::string again, ask_again(reask));
  SKL_TRY(Parsed second, parse(again));
  second.reask = reask;
  second.first_problems = first.problems;
  if (second.ok()) return second;
  return Error::failed("the model's answer could not be used, even after one re-ask: first answer: " +
                           describe(first.problems) + "; second answer: " + describe(second.problems),
                       "run 'skl retry' to ask again, or 'skl edit' to write the code by hand");
}

}  // namespace

// ---- Extraction --------------------------------------------------------------------------------

bool has_fence(std::string_view text) { return !fenced_blocks(text).empty(); }

std::string extract_code(std::string_view text) {
  auto blocks = fenced_blocks(text);
  if (blocks.empty()) return strip_blank_edges(text);
  bool any_python = std::any_of(blocks.begin(), blocks.end(), [](const Block& b) { return is_python(b.lang); });
  std::string out;
  for (const auto& b : blocks) {
    if (any_python ? !is_python(b.lang) : !b.lang.empty()) continue;
    std::string body = strip_blank_edges(b.body);
    if (body.empty()) continue;
    out += (out.empty() ? "" : "\n") + body;
  }
  return out;
}

Result<format::Json> extract_json(std::string_view text) {
  auto blocks = fenced_blocks(text);
  std::string candidate;
  for (const char* want : {"json", ""}) {
    for (const auto& b : blocks)
      if (b.lang == want) {
        candidate = b.body;
        break;
      }
    if (!candidate.empty()) break;
  }
  if (candidate.empty()) candidate = std::string(text);
  std::string why;
  try {
    return format::Json::parse(candidate);
  } catch (const format::Json::exception& e) {
    why = e.what();
  }
  // Prose around a bare object: from the first '{' to the last '}'.
  size_t b = candidate.find('{'), e = candidate.rfind('}');
  if (b != std::string::npos && e != std::string::npos && e > b) {
    auto inner = format::Json::parse(candidate.substr(b, e - b + 1), nullptr, false);
    if (!inner.is_discarded()) return inner;
  }
  return Error::invalid("the answer is not JSON: " + why);
}

// ---- Code answers ------------------------------------------------------------------------------

Result<ParsedAnswer> parse_answer(runtime::Runtime& rt, const std::string& answer, const std::string& expected) {
  ParsedAnswer pa;
  pa.answer = answer;
  bool fenced = has_fence(answer);
  pa.code = extract_code(answer);
  if (pa.code.empty()) {
    pa.problems.push_back(no_code_problem(fenced));
    return pa;
  }
  SKL_TRY(format::Json split, rt.parse("split", pa.code, expected));
  if (split.contains("error")) {
    pa.problems.push_back(syntax_problem(split.at("error"), fenced));
    return pa;
  }
  std::string function = split.at("function").get<std::string>();
  pa.function_source = split.at("function_source").get<std::string>();
  pa.task_code = split.at("task_code").get<std::string>();
  pa.calls = split.at("calls").get<std::vector<std::string>>();

  if (expected.empty()) {
    // Flat task code: any def is a problem. The splitter took the first def as "the" function and
    // reports the others as another function; say instead that none is allowed.
    if (!function.empty()) pa.problems.push_back(flat_def_problem(line_of(pa.code, pa.function_source), function));
    for (const auto& j : split.at("problems")) {
      Problem p = helper_problem(j, expected);
      if (p.message.find("another function") != std::string::npos) p = flat_def_problem(p.line, quoted_name(p.message));
      pa.problems.push_back(std::move(p));
    }
    std::sort(pa.problems.begin(), pa.problems.end(), [](const Problem& a, const Problem& b) { return a.line < b.line; });
    pa.task_code = pa.code;
    pa.function_source.clear();
    return pa;
  }

  for (const auto& j : split.at("problems")) pa.problems.push_back(helper_problem(j, expected));
  if (!pa.function_source.empty()) {
    std::string_view task = trim(pa.task_code);
    if (task.empty()) {
      Problem p;
      p.message = "no task code after the function '" + expected + "'";
      p.fix = "After the function, add the flat code that solves the task by calling '" + expected + "'.";
      pa.problems.push_back(std::move(p));
    } else {
      SKL_TRY(format::Json calls, rt.parse("calls", pa.task_code));
      if (calls.contains("calls")) {
        auto names = calls.at("calls").get<std::vector<std::string>>();
        if (std::find(names.begin(), names.end(), expected) == names.end()) {
          Problem p;
          p.message = "the task code does not call '" + expected + "'";
          p.fix = "Solve the task by calling '" + expected + "' from the task code, so the task tests the skill.";
          pa.problems.push_back(std::move(p));
        }
      }
    }
  }
  return pa;
}

std::string describe(const Problems& problems) {
  std::string s;
  for (const auto& p : problems) s += (s.empty() ? "" : "; ") + p.message;
  return s;
}

std::string reask_message(const Problems& problems) {
  std::string s = "Your answer could not be used:\n";
  for (const auto& p : problems) s += "- " + capitalized(p.message) + (p.fix.empty() ? "" : ". " + p.fix) + "\n";
  s += "\nAnswer again with the complete code in one ```python fenced block, fixing these problems and "
       "keeping the rest as it was.";
  return s;
}

Result<ParsedAnswer> parse_with_one_reask(runtime::Runtime& rt, const std::string& answer, const std::string& expected,
                                          const std::function<Result<std::string>(const std::string&)>& ask_again) {
  return with_one_reask<ParsedAnswer>(
      answer, [&](const std::string& a) { return parse_answer(rt, a, expected); }, ask_again);
}

// ---- Header answers ----------------------------------------------------------------------------

Result<ParsedHeader> parse_header_answer(runtime::Runtime& rt, const std::string& answer, const std::string& expected) {
  ParsedHeader ph;
  ph.answer = answer;
  bool fenced = has_fence(answer);
  ph.code = extract_code(answer);
  if (ph.code.empty()) {
    ph.problems.push_back(no_code_problem(fenced));
    return ph;
  }
  SKL_TRY(format::Json h, rt.parse("header", ph.code));
  if (h.contains("error")) {
    const auto& e = h.at("error");
    if (e.value("kind", std::string()) == "syntax") {
      ph.problems.push_back(syntax_problem(e, fenced));
    } else {
      Problem p;
      p.message = "the answer must hold one function, its header: " + e.value("message", std::string());
      p.fix = "Answer with exactly one def: the skill's def line, its docstring and `pass` as the body.";
      ph.problems.push_back(std::move(p));
    }
    return ph;
  }
  ph.name = h.at("name").get<std::string>();
  ph.signature = h.at("signature").get<std::string>();
  ph.docstring = h.at("docstring").get<std::string>();
  ph.header = h.at("header").get<std::string>();
  int line = h.value("line", 0);
  if (!expected.empty() && ph.name != expected) {
    Problem p;
    p.line = line;
    p.message = "the function is named '" + ph.name + "', not '" + expected + "'";
    p.fix = "Keep the name '" + expected + "'.";
    ph.problems.push_back(std::move(p));
  }
  if (trim(ph.docstring).empty()) {
    Problem p;
    p.line = line;
    p.message = "the function '" + ph.name + "' has no docstring";
    p.fix = "Add a docstring: a summary line, then what each parameter means (units, frames) and what it returns.";
    ph.problems.push_back(std::move(p));
  }
  SKL_TRY(format::Json check, rt.parse("check", ph.code));
  if (check.contains("problems"))
    for (const auto& j : check.at("problems")) ph.problems.push_back(helper_problem(j, ph.name));
  return ph;
}

Result<ParsedHeader> parse_header_with_one_reask(
    runtime::Runtime& rt, const std::string& answer, const std::string& expected,
    const std::function<Result<std::string>(const std::string&)>& ask_again) {
  return with_one_reask<ParsedHeader>(
      answer, [&](const std::string& a) { return parse_header_answer(rt, a, expected); }, ask_again);
}

// ---- Scene answers ------------------------------------------------------------------------------

ParsedScene parse_scene_answer(const std::string& answer, std::uint64_t seed) {
  ParsedScene ps;
  ps.answer = answer;
  auto add = [&](std::string message, std::string fix) { ps.problems.push_back({0, 0, std::move(message), std::move(fix)}); };
  auto j = extract_json(answer);
  if (!j) {
    add(j.error().message, "Answer with the scene in one ```json fenced block and nothing else in it.");
    return ps;
  }
  if (!j->is_object()) {
    add("the answer is JSON but not an object", "Answer with {\"spec\": \"...\"} or with {\"format_version\": 1, \"objects\": [...]}.");
    return ps;
  }
  if (j->contains("spec")) {
    if (!j->at("spec").is_string()) {
      add("\"spec\" is not a string", "Give the spec as one string, such as \"2 red blocks, 1 zone\".");
      return ps;
    }
    ps.spec = j->at("spec").get<std::string>();
    auto scene = sim::scene_from_spec(ps.spec, seed);
    if (!scene) {
      add("the spec \"" + ps.spec + "\" does not read: " + scene.error().message,
          "Use only the spec's vocabulary, or give every object with its position instead.");
      return ps;
    }
    ps.scene = std::move(*scene);
  } else if (j->contains("objects")) {
    format::Json rec = *j;
    if (!rec.contains("format_version")) rec["format_version"] = 1;
    auto scene = format::scene_from_json(rec, "the answer");
    if (!scene) {
      add("the scene does not read: " + scene.error().message, "Give every object the fields of the example, with valid values.");
      return ps;
    }
    if (scene->objects.empty()) {
      add("the scene has no objects", "Give at least one object.");
      return ps;
    }
    ps.scene = std::move(*scene);
  } else {
    add("the answer has neither \"spec\" nor \"objects\"", "Answer with {\"spec\": \"...\"} or with {\"format_version\": 1, \"objects\": [...]}.");
    return ps;
  }
  auto world = sim::World::create(ps.scene);
  if (!world) add("the scene cannot be simulated: " + world.error().message, "Fix the objects named.");
  return ps;
}

std::string scene_reask_message(const Problems& problems) {
  std::string s = "Your answer could not be used:\n";
  for (const auto& p : problems) s += "- " + capitalized(p.message) + (p.fix.empty() ? "" : ". " + p.fix) + "\n";
  s += "\nAnswer again with the scene in exactly one ```json fenced block, fixing these problems.";
  return s;
}

Result<ParsedScene> parse_scene_with_one_reask(const std::string& answer, std::uint64_t seed,
                                               const std::function<Result<std::string>(const std::string&)>& ask_again) {
  ParsedScene first = parse_scene_answer(answer, seed);
  if (first.ok()) return first;
  std::string reask = scene_reask_message(first.problems);
  SKL_TRY(std::string again, ask_again(reask));
  ParsedScene second = parse_scene_answer(again, seed);
  second.reask = reask;
  second.first_problems = first.problems;
  if (second.ok()) return second;
  return Error::failed("the model's scene could not be used, even after one re-ask: first answer: " + describe(first.problems) +
                           "; second answer: " + describe(second.problems),
                       "describe the scene differently, or give a compact spec such as \"2 red blocks, 1 blue block\"");
}

}  // namespace skl::prompts
