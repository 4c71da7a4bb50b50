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
  out += "\n";
  std::string body = trim_trailing_newlines(m.body);
  // Drop leading blank lines so the body never merges into the subject.
  size_t first = body.find_first_not_of("\n\r ");
  body = first == std::string::npos ? std::string() : body.substr(first);
  if (!body.empty()) out += "\n" + body + "\n";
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
  m.subject = std::string(lines[0]);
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
    body += lines[i];
    body += '\n';
  }
  m.body = trim_trailing_newlines(body);
  return m;
}

}  // namespace skl::format
