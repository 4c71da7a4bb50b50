// Canonical JSON and validating readers (CONVENTIONS: serialisation).
#pragma once

#include <nlohmann/json.hpp>

#include <string>
#include <string_view>

#include "repo_format/result.h"

namespace skl::format {

using Json = nlohmann::json;  // std::map-backed object: keys come out sorted

// Sorted keys, 2-space indent, final newline: the only form skl writes, so hashes and diffs are
// stable.
std::string canonical(const Json& j);

// Parses text; a syntax error names `source`, the line and the column; a number too large for a
// double ("1e999") names the JSON path too. Never throws.
Result<Json> parse_json(std::string_view text, std::string_view source);

// JSON strings are Unicode: text that is not UTF-8 cannot go into a record, and canonical()
// refuses it. The length of the UTF-8 sequence at s[i], or 0 when the bytes there are not UTF-8
// (overlong forms, surrogates and code points above U+10FFFF included).
size_t utf8_length(std::string_view s, size_t i);
// The offset of the first byte of `s` that is not UTF-8, or npos.
size_t invalid_utf8_at(std::string_view s);
// "<what> is not valid UTF-8: byte 0xff at line 3, column 12" when it is not, else empty.
std::string utf8_problem(std::string_view s, std::string_view what);

// A bad field while reading a record. Thrown only inside the readers of this folder and turned
// into an Error at their boundary, so the message always carries the JSON path ("$.objects[2].size").
struct PathError {
  std::string path;
  std::string message;
};

// Typed access to one JSON object with its path; every accessor validates.
class Fields {
 public:
  Fields(const Json& j, std::string path);  // throws PathError unless j is an object

  const std::string& path() const { return m_path; }
  bool has(const char* key) const;
  const Json& raw(const char* key) const;  // required, any type

  std::string str(const char* key) const;
  std::string opt_str(const char* key, std::string fallback = {}) const;
  double num(const char* key) const;
  double opt_num(const char* key, double fallback) const;
  long long integer(const char* key) const;
  bool boolean(const char* key) const;
  Fields object(const char* key) const;
  const Json& array(const char* key) const;
  std::string sub(const char* key) const { return m_path + "." + key; }

  // Rejects keys this reader does not know (a typo in a hand-written record is an error).
  void only(std::initializer_list<const char*> keys) const;

 private:
  const Json& m_j;
  std::string m_path;
};

// The JSON type name used in error messages ("string", "number", …).
std::string type_name(const Json& j);
[[noreturn]] void fail_at(const std::string& path, const std::string& message);

// Reads `format_version` and rejects versions newer than `supported`.
int check_format_version(const Fields& f, int supported, std::string_view what);

}  // namespace skl::format
