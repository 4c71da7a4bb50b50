// Expected failures as values (CONVENTIONS: errors and ownership).
// A Result<T> holds either a T or an Error; Error carries what the CLI needs to print a git-style
// message ("error: …" plus an optional "hint: …") and to pick the exit code.
#pragma once

#include <optional>
#include <stdexcept>
#include <string>
#include <utility>
#include <variant>

namespace skl {

enum class ErrorKind {
  invalid,      // bad input from the user: names, revisions, records, arguments (exit 2)
  not_found,    // a named thing does not exist (exit 2)
  conflict,     // merge conflict, concurrent modification, non-fast-forward (exit 1)
  failed,       // the operation ran and failed: push rejected, fsck problems (exit 1)
  environment,  // the machine or a server is the problem: network, disk, missing tool (exit 3)
};

struct Error {
  ErrorKind kind = ErrorKind::failed;
  std::string message;  // lowercase, no full stop: "no skill named 'foo'"
  std::string hint;     // optional next step: "run 'skl log' to see the skills"

  static Error invalid(std::string m, std::string h = {}) { return {ErrorKind::invalid, std::move(m), std::move(h)}; }
  static Error not_found(std::string m, std::string h = {}) { return {ErrorKind::not_found, std::move(m), std::move(h)}; }
  static Error conflict(std::string m, std::string h = {}) { return {ErrorKind::conflict, std::move(m), std::move(h)}; }
  static Error failed(std::string m, std::string h = {}) { return {ErrorKind::failed, std::move(m), std::move(h)}; }
  static Error environment(std::string m, std::string h = {}) { return {ErrorKind::environment, std::move(m), std::move(h)}; }
};

inline int exit_code_for(ErrorKind k) {
  switch (k) {
    case ErrorKind::invalid:
    case ErrorKind::not_found: return 2;
    case ErrorKind::conflict:
    case ErrorKind::failed: return 1;
    case ErrorKind::environment: return 3;
  }
  return 1;
}

// Thrown for broken invariants and failures of the machinery itself (a libgit2 call that should
// not fail). main() turns it into "fatal: …" and exit code 3; it is never used for user mistakes.
struct Fatal : std::runtime_error {
  using std::runtime_error::runtime_error;
};

template <typename T>
class [[nodiscard]] Result {
 public:
  Result(T value) : m_v(std::in_place_index<0>, std::move(value)) {}
  Result(Error error) : m_v(std::in_place_index<1>, std::move(error)) {}

  explicit operator bool() const { return m_v.index() == 0; }
  bool ok() const { return m_v.index() == 0; }
  T& value() & { return std::get<0>(m_v); }
  T&& value() && { return std::get<0>(std::move(m_v)); }
  const T& value() const& { return std::get<0>(m_v); }
  T* operator->() { return &std::get<0>(m_v); }
  const T* operator->() const { return &std::get<0>(m_v); }
  T& operator*() { return std::get<0>(m_v); }
  const Error& error() const { return std::get<1>(m_v); }

 private:
  std::variant<T, Error> m_v;
};

struct Ok {};
using Status = Result<Ok>;
inline Status ok() { return Ok{}; }

}  // namespace skl

// Propagates an Error to the caller: SKL_TRY(auto x, f()); or SKL_TRY_STATUS(g());
#define SKL_CONCAT_(a, b) a##b
#define SKL_CONCAT(a, b) SKL_CONCAT_(a, b)
#define SKL_TRY_IMPL(tmp, decl, expr) \
  auto tmp = (expr);                  \
  if (!tmp) return tmp.error();       \
  decl = std::move(tmp).value()
#define SKL_TRY(decl, expr) SKL_TRY_IMPL(SKL_CONCAT(skl_try_, __LINE__), decl, expr)
#define SKL_TRY_STATUS(expr)                              \
  do {                                                    \
    auto skl_try_status_ = (expr);                        \
    if (!skl_try_status_) return skl_try_status_.error(); \
  } while (0)
