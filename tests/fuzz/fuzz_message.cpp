// Commit messages (repo_format/message.*): every pulled commit's subject, body and Skl-* trailers
// are read with parse_message. Any bytes parse; trailer keys are what git takes for trailer keys.
// And what skl writes reads back: a message built from the input (NUL-separated subject, body,
// then key/value pairs) goes through format_message and parse_message unchanged, as
// repo_format/message.h promises (subject and values folded to one line, the body's blank edges
// trimmed).
#include <vector>

#include "repo_format/message.h"
#include "tests/fuzz/fuzz_support.h"

using namespace skl;

namespace {

bool is_space(char c) { return c == '\n' || c == '\r' || c == '\t' || c == ' '; }

std::string folded(std::string_view s) {
  std::string out;
  bool space = false;
  for (char c : s) {
    if (is_space(c)) {
      space = !out.empty();
      continue;
    }
    if (space) out.push_back(' ');
    space = false;
    out.push_back(c);
  }
  return out;
}

bool key_char(char c) { return (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '-'; }

// The body as format_message keeps it: trailing blanks and leading blank lines dropped.
std::string kept_body(std::string b) {
  while (!b.empty() && (b.back() == '\n' || b.back() == ' ' || b.back() == '\r')) b.pop_back();
  size_t first = b.find_first_not_of("\n\r ");
  if (first == std::string::npos) return {};
  size_t line_start = b.rfind('\n', first);
  return b.substr(line_start == std::string::npos ? 0 : line_start + 1);
}

std::string show(const format::CommitMessage& m) {
  std::string s = "subject [" + m.subject + "]\nbody [" + m.body + "]\n";
  for (const auto& [k, v] : m.trailers) s += "trailer [" + k + "] [" + v + "]\n";
  return s;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, size_t size) {
  std::string_view text = fuzz::text_of(data, size);

  format::CommitMessage parsed = format::parse_message(text);
  for (const auto& [k, v] : parsed.trailers) {
    SKL_FUZZ_REQUIRE(!k.empty(), show(parsed));
    for (char c : k) SKL_FUZZ_REQUIRE(key_char(c), show(parsed));
  }
  (void)parsed.trailer(format::k_trailer_event);
  (void)format::is_event_kind(parsed.trailer(format::k_trailer_event));

  // Round trip of a message skl would write.
  std::vector<std::string_view> parts;
  for (size_t start = 0;;) {
    size_t z = text.find('\0', start);
    parts.push_back(text.substr(start, z == std::string_view::npos ? std::string_view::npos : z - start));
    if (z == std::string_view::npos) break;
    start = z + 1;
  }
  format::CommitMessage m;
  m.subject = std::string(parts[0]);
  if (parts.size() > 1) m.body = std::string(parts[1]);
  std::vector<std::pair<std::string, std::string>> want_trailers;
  for (size_t i = 2; i + 1 < parts.size(); i += 2) {
    std::string key;
    for (char c : parts[i])
      if (key_char(c)) key.push_back(c);
    if (key.empty()) continue;
    m.add(key, std::string(parts[i + 1]));
    std::string v = folded(parts[i + 1]);
    if (!v.empty()) want_trailers.emplace_back(key, v);
  }
  const std::string raw = format::format_message(m);
  format::CommitMessage back = format::parse_message(raw);
  std::string want_subject = folded(m.subject);
  if (want_subject.empty()) want_subject = "skl event";
  const std::string why = "written:\n" + raw + "\nread back:\n" + show(back);
  SKL_FUZZ_REQUIRE(back.subject == want_subject, why);
  // Without trailers, a body whose last paragraph looks like trailers is read as trailers, as git
  // reads it; with trailers, the trailer block is unambiguous.
  if (!want_trailers.empty()) {
    SKL_FUZZ_REQUIRE(back.trailers == want_trailers, why);
    SKL_FUZZ_REQUIRE(back.body == kept_body(m.body), why);
  }
  return 0;
}
