// A POST's JSON body for the workbench's routes (internal to web/): typed reads of its fields,
// each a clear 400 naming the field when missing, mistyped, too long, not UTF-8 or holding a
// control character.
#pragma once

#include <cstdint>
#include <cstdio>
#include <string>

#include "repo_format/json_io.h"
#include "repo_format/result.h"

namespace skl::web {

inline constexpr size_t k_max_text = 16 * 1024;      // a task, a correction, a hint, a note
inline constexpr size_t k_max_code = 1024 * 1024;    // a skill's source or task code edited in the page

// The request's JSON object and typed reads of its fields, each a clear 400 when wrong.
class Body {
 public:
  using Json = format::Json;
  static Result<Body> parse(const std::string& text) {
    SKL_TRY(Json j, format::parse_json(text, "the request"));
    if (!j.is_object()) return Error::invalid("the request is a JSON object");
    return Body(std::move(j));
  }
  Result<std::string> text(const char* key, bool required, size_t max = k_max_text) const {
    if (!m_j.contains(key) || m_j[key].is_null()) {
      if (required) return Error::invalid(std::string("the request needs \"") + key + "\"");
      return std::string();
    }
    if (!m_j[key].is_string()) return Error::invalid(std::string("\"") + key + "\" is a string");
    std::string v = m_j[key].get<std::string>();
    if (v.size() > max) return Error::invalid(std::string("\"") + key + "\" is longer than " + std::to_string(max) + " bytes");
    if (std::string p = format::utf8_problem(v, std::string("\"") + key + "\""); !p.empty()) return Error::invalid(p);
    for (size_t i = 0; i < v.size(); ++i) {  // what a terminal or a prompt must not be handed
      unsigned char c = static_cast<unsigned char>(v[i]);
      if ((c < 0x20 && c != '\n' && c != '\t' && c != '\r') || c == 0x7f) {
        char b[8];
        std::snprintf(b, sizeof b, "0x%02x", c);
        return Error::invalid(std::string("\"") + key + "\" holds the control character " + b + " at byte " + std::to_string(i));
      }
    }
    if (required && v.find_first_not_of(" \t\r\n") == std::string::npos)
      return Error::invalid(std::string("\"") + key + "\" is empty");
    return v;
  }
  Result<std::int64_t> integer(const char* key, std::int64_t lo, std::int64_t hi, std::int64_t fallback) const {
    if (!m_j.contains(key) || m_j[key].is_null()) return fallback;
    if (!m_j[key].is_number_integer() && !m_j[key].is_number_unsigned())
      return Error::invalid(std::string("\"") + key + "\" is a whole number");
    if (m_j[key].is_number_unsigned() && m_j[key].get<std::uint64_t>() > static_cast<std::uint64_t>(hi))
      return Error::invalid(std::string("\"") + key + "\" must be from " + std::to_string(lo) + " to " + std::to_string(hi));
    std::int64_t v = m_j[key].get<std::int64_t>();
    if (v < lo || v > hi)
      return Error::invalid(std::string("\"") + key + "\" must be from " + std::to_string(lo) + " to " + std::to_string(hi));
    return v;
  }
  Result<double> real(const char* key, double lo, double hi, double fallback) const {
    if (!m_j.contains(key) || m_j[key].is_null()) return fallback;
    if (!m_j[key].is_number()) return Error::invalid(std::string("\"") + key + "\" is a number");
    double v = m_j[key].get<double>();
    if (!(v >= lo && v <= hi))
      return Error::invalid(std::string("\"") + key + "\" must be from " + format::Json(lo).dump() + " to " + format::Json(hi).dump());
    return v;
  }
  Result<bool> flag(const char* key) const {
    if (!m_j.contains(key) || m_j[key].is_null()) return false;
    if (!m_j[key].is_boolean()) return Error::invalid(std::string("\"") + key + "\" is true or false");
    return m_j[key].get<bool>();
  }

 private:
  explicit Body(Json j) : m_j(std::move(j)) {}
  Json m_j;
};

}  // namespace skl::web
