#include "repo_format/json_io.h"

#include <algorithm>

namespace skl::format {

std::string canonical(const Json& j) {
  std::string s = j.dump(2, ' ', false, Json::error_handler_t::strict);
  s.push_back('\n');
  return s;
}

Result<Json> parse_json(std::string_view text, std::string_view source) {
  // Turns a byte offset into line and column, which is what an editor shows.
  auto at = [&](size_t offset) {
    offset = std::min(offset, text.size());
    size_t line = 1 + std::count(text.begin(), text.begin() + static_cast<long>(offset), '\n');
    size_t last_nl = text.rfind('\n', offset == 0 ? 0 : offset - 1);
    size_t column = (last_nl == std::string_view::npos || offset == 0) ? offset + 1 : offset - last_nl;
    return std::string(source) + ": invalid JSON at line " + std::to_string(line) + ", column " + std::to_string(column);
  };
  try {
    return Json::parse(text.begin(), text.end());
  } catch (const Json::parse_error& e) {
    std::string what = e.what();
    // nlohmann's message: "[json.exception.parse_error.101] parse error at line 1, column 2: syntax error ..."
    auto colon = what.find(": ", what.find("parse error"));
    std::string detail = colon == std::string::npos ? what : what.substr(colon + 2);
    return Error::invalid(at(e.byte == 0 ? 0 : e.byte - 1) + ": " + detail);
  } catch (const Json::out_of_range& e) {
    // A number no double holds ("1e999"): "[json.exception.out_of_range.406] number overflow parsing '1e999'".
    // The exception has no offset; the number's text does, at its first occurrence.
    std::string what = e.what();
    size_t q = what.find('\'');
    std::string number = q == std::string::npos ? "" : what.substr(q + 1, what.rfind('\'') - q - 1);
    size_t pos = number.empty() ? std::string_view::npos : text.find(number);
    return Error::invalid((pos == std::string_view::npos ? std::string(source) + ": invalid JSON" : at(pos)) +
                          ": the number " + (number.empty() ? "" : number + " ") + "is out of range");
  }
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
  for (const auto& [k, v] : m_j.items()) {
    bool known = std::any_of(keys.begin(), keys.end(), [&key = k](const char* a) { return key == a; });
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
