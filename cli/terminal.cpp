// Text on its way to a terminal: the one place where control characters are shown instead of
// sent (issue 13), and where skl's own colour codes get through.
#include "cli/terminal.h"

#include <cstdio>
#include <random>

namespace skl::cli {

namespace {

// The colour codes colored() adds are the only control characters skl means to send, and they
// reach out() inside text that also holds repository content and code output, which can contain
// the same bytes. So colored() writes each code behind a key drawn once per process from the
// system's random source, and for_terminal() passes a code to the terminal only behind that key:
// a pulled repository was written before the key existed, and code runs in a sandboxed process
// that cannot read skl's memory, so neither can forge it. Every other control character is shown.
const std::string& colour_key() {
  static const std::string key = [] {
    std::random_device rd;  // /dev/urandom
    std::string k = "\033";
    const char* hex = "0123456789abcdef";
    for (int i = 0; i < 32; ++i) k += hex[rd() & 15];
    return k;
  }();
  return key;
}

void append_visible(std::string& o, std::string_view s, bool keep_layout) {
  char b[8];
  for (size_t i = 0; i < s.size();) {
    auto c = static_cast<unsigned char>(s[i]);
    if (c < 0x20 || c == 0x7F) {
      if (keep_layout && (c == '\n' || c == '\t')) o += static_cast<char>(c);
      else {
        o += '^';
        o += static_cast<char>(c == 0x7F ? '?' : c + 0x40);
      }
      ++i;
      continue;
    }
    size_t n = format::utf8_length(s, i);
    if (n == 0) {
      std::snprintf(b, sizeof b, "\\x%02x", c);
      o += b;
      ++i;
    } else if (n == 2 && c == 0xC2 && static_cast<unsigned char>(s[i + 1]) < 0xA0) {  // U+0080..U+009F
      std::snprintf(b, sizeof b, "\\u%04x", static_cast<unsigned char>(s[i + 1]));
      o += b;
      i += 2;
    } else {
      o.append(s, i, n);
      i += n;
    }
  }
}

}  // namespace

std::string for_terminal(std::string_view text) {
  const std::string& key = colour_key();
  std::string o;
  o.reserve(text.size());
  size_t start = 0;
  for (size_t at = text.find(key); at != std::string_view::npos; at = text.find(key, start)) {
    append_visible(o, text.substr(start, at - start), true);
    // An SGR code: '[', digits and ';', 'm'.
    size_t end = at + key.size();
    if (end < text.size() && text[end] == '[') {
      size_t m = text.find_first_not_of("0123456789;", end + 1);
      if (m != std::string_view::npos && text[m] == 'm') {
        o += '\033';
        o.append(text, end, m + 1 - end);
        start = m + 1;
        continue;
      }
    }
    o += "^[";  // a key without a code (colored() never writes one): shown as the ESC it starts with
    start = at + key.size();
  }
  append_visible(o, text.substr(start), true);
  return o;
}

std::string visible(std::string_view s) {
  std::string o;
  o.reserve(s.size());
  append_visible(o, s, true);
  return o;
}

std::string visible_line(std::string_view s) {
  std::string o;
  o.reserve(s.size());
  append_visible(o, s, false);
  return o;
}

std::string colored(const std::string& s, const char* ansi, bool enabled) {
  if (!enabled || !ansi || ansi[0] != '\033' || ansi[1] != '[') return s;
  return colour_key() + (ansi + 1) + s + colour_key() + "[0m";
}

std::string json_text(const format::Json& j) {
  // format::canonical() refuses text that is not UTF-8 (records must not hold it); for printing,
  // replace those bytes (U+FFFD), so a bad record is shown instead of ending skl.
  std::string s = j.dump(2, ' ', false, format::Json::error_handler_t::replace);
  std::string o;
  o.reserve(s.size() + 1);
  char b[8];
  for (size_t i = 0; i < s.size(); ++i) {
    auto c = static_cast<unsigned char>(s[i]);
    // Outside strings JSON is printable ASCII, so these bytes are inside strings, where the
    // escape is the same value.
    if (c == 0x7F) {
      o += "\\u007f";
    } else if (c == 0xC2 && i + 1 < s.size() && static_cast<unsigned char>(s[i + 1]) < 0xA0) {
      std::snprintf(b, sizeof b, "\\u%04x", static_cast<unsigned char>(s[i + 1]));
      o += b;
      ++i;
    } else {
      o += static_cast<char>(c);
    }
  }
  o += '\n';
  return o;
}

}  // namespace skl::cli
