#include "repo_format/message.h"

#include <algorithm>

namespace skl::format {
namespace {

std::string one_line(std::string_view s) {
  std::string out;
  bool space = false;
  for (char c : s) {
    if (c == '\n' || c == '\r' || c == '\t' || c == ' ') {
      space = !out.empty();
      continue;
    }
    if (space) out.push_back(' ');
    space = false;
    out.push_back(c);
  }
  return out;
}

std::string trim_trailing_newlines(std::string_view s) {
  size_t end = s.size();
  while (end > 0 && (s[end - 1] == '\n' || s[end - 1] == ' ' || s[end - 1] == '\r')) --end;
  return std::string(s.substr(0, end));
}

bool is_trailer_line(std::string_view line, std::string* key, std::string* value) {
  auto colon = line.find(": ");
  if (colon == std::string_view::npos || colon == 0) return false;
  for (char c : line.substr(0, colon))
    if (!((c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '-')) return false;
  if (key) *key = std::string(line.substr(0, colon));
  if (value) *value = std::string(line.substr(colon + 2));
  return true;
}

// `git interpret-trailers` stops reading a message at the first line that starts with "---" and a
// space or the line's end (the divider before a patch) and at a scissors line ("# --- >8 ---"), so
// such a line in the user's text would hide every trailer after it. A line that looks like one,
// leading spaces aside, is written with one more leading space and read back with one less: git
// no longer sees it, and the text round-trips.
bool hides_trailers_from_git(std::string_view line) {
  size_t k = line.find_first_not_of(' ');
  if (k == std::string_view::npos) return false;
  std::string_view rest = line.substr(k);
  if (rest.substr(0, 3) == "---")
    return rest.size() == 3 || rest[3] == ' ' || rest[3] == '\t' || rest[3] == '\r' || rest[3] == '\v' || rest[3] == '\f';
  return rest.rfind("# ------------------------ >8 ------------------------", 0) == 0;
}

std::string escape_line(std::string_view line) {
  return hides_trailers_from_git(line) ? " " + std::string(line) : std::string(line);
}

std::string unescape_line(std::string_view line) {
  if (!line.empty() && line[0] == ' ' && hides_trailers_from_git(line)) line.remove_prefix(1);
  return std::string(line);
}

std::vector<std::string_view> split_lines(std::string_view s) {
  std::vector<std::string_view> lines;
  size_t start = 0;
  while (start <= s.size()) {
    size_t nl = s.find('\n', start);
    if (nl == std::string_view::npos) {
      if (start < s.size()) lines.push_back(s.substr(start));
      break;
    }
    lines.push_back(s.substr(start, nl - start));
    start = nl + 1;
  }
  return lines;
}

}  // namespace

const std::vector<std::string_view>& event_kinds() {
  static const std::vector<std::string_view> kinds = {
      "init", "propose", "refine-header", "generate", "correct", "hint",   "edit",  "rollout", "accept",
      "abandon", "revert", "branch",      "merge",    "import",  "mv",     "rm",    "task",    "scene"};
  return kinds;
}

bool is_event_kind(std::string_view kind) {
  const auto& k = event_kinds();
  return std::find(k.begin(), k.end(), kind) != k.end();
}

std::string CommitMessage::trailer(std::string_view key) const {
  for (const auto& [k, v] : trailers)
    if (k == key) return v;
  return {};
}

std::vector<std::string> CommitMessage::trailers_named(std::string_view key) const {
  std::vector<std::string> out;
  for (const auto& [k, v] : trailers)
    if (k == key) out.push_back(v);
  return out;
}

void CommitMessage::add(std::string key, std::string value) {
  std::string v = one_line(value);
  if (!v.empty()) trailers.emplace_back(std::move(key), std::move(v));
}

std::string format_message(const CommitMessage& m) {
  std::string out = one_line(m.subject);
  if (out.empty()) out = "skl event";
  out = escape_line(out) + "\n";
  std::string body = trim_trailing_newlines(m.body);
  // Drop leading blank lines so the body never merges into the subject; keep the first line's
  // indentation.
  size_t first = body.find_first_not_of("\n\r ");
  size_t line_start = first == std::string::npos ? first : body.rfind('\n', first);
  body = first == std::string::npos ? std::string() : body.substr(line_start == std::string::npos ? 0 : line_start + 1);
  if (!body.empty()) {
    out += "\n";
    for (auto line : split_lines(body)) out += escape_line(line) + "\n";
  }
  bool any = false;
  for (const auto& [k, v] : m.trailers) {
    std::string value = one_line(v);
    if (value.empty()) continue;
    if (!any) out += "\n";
    any = true;
    out += k + ": " + value + "\n";
  }
  return out;
}

CommitMessage parse_message(std::string_view raw) {
  CommitMessage m;
  auto lines = split_lines(raw);
  if (lines.empty()) return m;
  m.subject = unescape_line(lines[0]);
  // Paragraphs after the subject; the last one is the trailer block when every line is a trailer.
  size_t end = lines.size();
  while (end > 1 && lines[end - 1].empty()) --end;
  size_t start = end;
  while (start > 1 && !lines[start - 1].empty()) --start;
  bool trailers = start > 1 && start < end;
  for (size_t i = start; trailers && i < end; ++i) trailers = is_trailer_line(lines[i], nullptr, nullptr);
  if (trailers) {
    for (size_t i = start; i < end; ++i) {
      std::string k, v;
      is_trailer_line(lines[i], &k, &v);
      m.trailers.emplace_back(std::move(k), std::move(v));
    }
    end = start;
  }
  size_t body_start = 1;
  while (body_start < end && lines[body_start].empty()) ++body_start;
  std::string body;
  for (size_t i = body_start; i < end; ++i) {
    body += unescape_line(lines[i]);
    body += '\n';
  }
  m.body = trim_trailing_newlines(body);
  return m;
}

}  // namespace skl::format
