// A skl repository: a git repository whose HEAD tree holds skl.json (SPEC §4). The engine talks
// plain data only; cli/ parses arguments, reads the environment and prints.
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "repo_format/records.h"
#include "repo_format/result.h"

namespace skl::engine {

struct Identity {
  std::string name;
  std::string email;
};

// What every operation knows about its caller; recorded in the operation log.
struct OpContext {
  std::string command_line;          // "skl edit foo --file x.py"
  std::optional<Identity> identity;  // overrides the git config's user.name / user.email
  int lock_timeout_ms = 60000;       // how long a writer waits for another skl writer
};

// A warning the CLI should print (on stderr) after an operation that otherwise succeeded.
struct Warning {
  std::string message;
  std::string hint;
};

struct RepoImpl;

class Repo {
 public:
  // Creates DIR (if needed) as a git repository with branch main and a first commit holding
  // skl.json (event init). Fails when DIR already holds a git repository.
  static Result<Repo> init(const std::string& dir, const OpContext& ctx);
  // Finds the repository containing `start_dir` (searching upwards) and checks it is a skl one.
  static Result<Repo> open(const std::string& start_dir, const OpContext& ctx);

  Repo(Repo&&) noexcept;
  Repo& operator=(Repo&&) noexcept;
  ~Repo();

  std::string workdir() const;  // with a trailing '/'
  std::string git_dir() const;  // with a trailing '/'
  // The short name of the checked-out branch ("main"), or an error when HEAD is detached.
  Result<std::string> current_branch() const;

  // Warnings collected by operations since the last call (index rebuilt, local changes kept …).
  std::vector<Warning> take_warnings();

  RepoImpl& impl() { return *m_impl; }
  const RepoImpl& impl() const { return *m_impl; }

 private:
  explicit Repo(std::unique_ptr<RepoImpl> impl);
  std::unique_ptr<RepoImpl> m_impl;
};

}  // namespace skl::engine
