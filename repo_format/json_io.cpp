#include "repo_format/json_io.h"

#include <algorithm>
#include <cstdio>
#include <vector>

namespace skl::format {

std::string canonical(const Json& j) {
  std::string s = j.dump(2, ' ', false, Json::error_handler_t::strict);
  s.push_back('\n');
  return s;
}

namespace {

// "line 3, column 14" of a byte offset into `text` (0-based), which is what an editor shows.
std::string line_column(std::string_view text, size_t offset) {
  offset = std::min(offset, text.size());
  size_t line = 1 + static_cast<size_t>(std::count(text.begin(), text.begin() + static_cast<long>(offset), '\n'));
  size_t last_nl = offset == 0 ? std::string_view::npos : text.rfind('\n', offset - 1);
  size_t column = last_nl == std::string_view::npos ? offset + 1 : offset - last_nl;
  return "line " + std::to_string(line) + ", column " + std::to_string(column);
}

// nlohmann's DOM parser throws out_of_range 406 for a number too large for a double ("1e999")
// without saying where. Its SAX interface reports the same failure with the offset, so the text
// is read once more with this handler, which keeps the JSON path of the value being read.
class Locator final : public nlohmann::json_sax<Json> {
 public:
  bool null() override { return value(); }
  bool boolean(bool) override { return value(); }
  bool number_integer(number_integer_t) override { return value(); }
  bool number_unsigned(number_unsigned_t) override { return value(); }
  bool number_float(number_float_t, const string_t&) override { return value(); }
  bool string(string_t&) override { return value(); }
  bool binary(binary_t&) override { return value(); }
  bool start_object(std::size_t) override { return open(false); }
  bool key(string_t& k) override {
    m_stack.back().key = k;
    return true;
  }
  bool end_object() override { return close(); }
  bool start_array(std::size_t) override { return open(true); }
  bool end_array() override { return close(); }
  bool parse_error(std::size_t position, const std::string& token, const nlohmann::detail::exception&) override {
    // `position` is just past the token: the error names where it starts.
    m_offset = position >= token.size() ? position - token.size() : 0;
    m_token = token;
    m_path = "$";
    for (const Frame& f : m_stack) m_path += f.array ? "[" + std::to_string(f.next) + "]" : "." + f.key;
    return false;
  }

  size_t offset() const { return m_offset; }
  const std::string& path() const { return m_path; }
  const std::string& token() const { return m_token; }

 private:
  struct Frame {
    bool array = false;
    size_t next = 0;  // in an array: the index of the element being read
    std::string key;  // in an object: the key of the member being read
  };
  bool value() {
    if (!m_stack.empty() && m_stack.back().array) ++m_stack.back().next;
    return true;
  }
  bool open(bool array) {
    m_stack.push_back({array, 0, {}});
    return true;
  }
  bool close() {
    m_stack.pop_back();
    return value();
  }
  std::vector<Frame> m_stack;
  size_t m_offset = 0;
  std::string m_path = "$", m_token;
};

}  // namespace

Result<Json> parse_json(std::string_view text, std::string_view source) {
  try {
    return Json::parse(text.begin(), text.end());
  } catch (const Json::parse_error& e) {
    std::string what = e.what();
    // nlohmann's message: "[json.exception.parse_error.101] parse error at line 1, column 2: syntax error ..."
    auto colon = what.find(": ", what.find("parse error"));
    std::string detail = colon == std::string::npos ? what : what.substr(colon + 2);
    // nlohmann quotes the bytes it last read, which may be the very bytes that are not UTF-8: an
    // error message must be text (it goes into --json and test notes), so they become \xNN.
    std::string text_detail;
    for (size_t i = 0; i < detail.size();) {
      if (size_t n = utf8_length(detail, i)) {
        text_detail.append(detail, i, n);
        i += n;
      } else {
        char b[8];
        std::snprintf(b, sizeof b, "\\x%02x", static_cast<unsigned char>(detail[i++]));
        text_detail += b;
      }
    }
    detail = std::move(text_detail);
    return Error::invalid(std::string(source) + ": invalid JSON at " + line_column(text, e.byte == 0 ? 0 : e.byte - 1) +
                          ": " + detail);
  } catch (const Json::out_of_range&) {
    Locator where;
    Json::sax_parse(text.begin(), text.end(), &where);
    return Error::invalid(std::string(source) + ": " + where.path() + ": the number '" + where.token() +
                              "' at " + line_column(text, where.offset()) + " is out of range",
                          "numbers must fit a double (about 1.8e308)");
  }
}

size_t utf8_length(std::string_view s, size_t i) {
  auto at = [&](size_t k) { return i + k < s.size() ? static_cast<unsigned char>(s[i + k]) : 0u; };
  auto cont = [&](size_t k) { return (at(k) & 0xC0) == 0x80; };
  unsigned b = at(0);
  if (i >= s.size()) return 0;
  if (b < 0x80) return 1;
  if (b >= 0xC2 && b <= 0xDF) return cont(1) ? 2 : 0;
  if (b >= 0xE0 && b <= 0xEF) {
    unsigned lo = b == 0xE0 ? 0xA0 : 0x80, hi = b == 0xED ? 0x9F : 0xBF;
    return at(1) >= lo && at(1) <= hi && cont(2) ? 3 : 0;
  }
  if (b >= 0xF0 && b <= 0xF4) {
    unsigned lo = b == 0xF0 ? 0x90 : 0x80, hi = b == 0xF4 ? 0x8F : 0xBF;
    return at(1) >= lo && at(1) <= hi && cont(2) && cont(3) ? 4 : 0;
  }
  return 0;
}

size_t invalid_utf8_at(std::string_view s) {
  for (size_t i = 0; i < s.size();) {
    size_t n = utf8_length(s, i);
    if (n == 0) return i;
    i += n;
  }
  return std::string_view::npos;
}

std::string utf8_problem(std::string_view s, std::string_view what) {
  size_t at = invalid_utf8_at(s);
  if (at == std::string_view::npos) return {};
  char byte[8];
  std::snprintf(byte, sizeof byte, "0x%02x", static_cast<unsigned char>(s[at]));
  return std::string(what) + " is not valid UTF-8: byte " + byte + " at " + line_column(s, at);
}

std::string type_name(const Json& j) {
  switch (j.type()) {
    case Json::value_t::null: return "null";
    case Json::value_t::object: return "object";
    case Json::value_t::array: return "array";
    case Json::value_t::string: return "string";
    case Json::value_t::boolean: return "boolean";
    case Json::value_t::number_integer:
    case Json::value_t::number_unsigned: return "integer";
    case Json::value_t::number_float: return "number";
    default: return "value";
  }
}

void fail_at(const std::string& path, const std::string& message) { throw PathError{path, message}; }

Fields::Fields(const Json& j, std::string path) : m_j(j), m_path(std::move(path)) {
  if (!j.is_object()) fail_at(m_path, "expected an object, got " + type_name(j));
}

bool Fields::has(const char* key) const { return m_j.contains(key); }

const Json& Fields::raw(const char* key) const {
  auto it = m_j.find(key);
  if (it == m_j.end()) fail_at(sub(key), "missing");
  return *it;
}

std::string Fields::str(const char* key) const {
  const Json& v = raw(key);
  if (!v.is_string()) fail_at(sub(key), "expected a string, got " + type_name(v));
  return v.get<std::string>();
}

std::string Fields::opt_str(const char* key, std::string fallback) const {
  if (!has(key) || m_j.at(key).is_null()) return fallback;
  return str(key);
}

double Fields::num(const char* key) const {
  const Json& v = raw(key);
  if (!v.is_number()) fail_at(sub(key), "expected a number, got " + type_name(v));
  return v.get<double>();
}

double Fields::opt_num(const char* key, double fallback) const { return has(key) ? num(key) : fallback; }

long long Fields::integer(const char* key) const {
  const Json& v = raw(key);
  if (!v.is_number_integer()) fail_at(sub(key), "expected an integer, got " + type_name(v));
  return v.get<long long>();
}

bool Fields::boolean(const char* key) const {
  const Json& v = raw(key);
  if (!v.is_boolean()) fail_at(sub(key), "expected true or false, got " + type_name(v));
  return v.get<bool>();
}

Fields Fields::object(const char* key) const { return Fields(raw(key), sub(key)); }

const Json& Fields::array(const char* key) const {
  const Json& v = raw(key);
  if (!v.is_array()) fail_at(sub(key), "expected an array, got " + type_name(v));
  return v;
}

void Fields::only(std::initializer_list<const char*> keys) const {
  // Not a structured binding: clang 14 (the fuzzing build) cannot capture one in a lambda.
  for (const auto& item : m_j.items()) {
    const std::string& k = item.key();
    bool known = std::any_of(keys.begin(), keys.end(), [&](const char* a) { return k == a; });
    if (!known) fail_at(m_path + "." + k, "unknown field");
  }
}

int check_format_version(const Fields& f, int supported, std::string_view what) {
  long long v = f.integer("format_version");
  if (v < 1) fail_at(f.sub("format_version"), "must be at least 1");
  if (v > supported)
    fail_at(f.sub("format_version"), std::string(what) + " format " + std::to_string(v) +
                                         " is newer than this skl supports (" + std::to_string(supported) +
                                         "); upgrade skl");
  return static_cast<int>(v);
}

}  // namespace skl::format
