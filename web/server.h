// skl serve: the local web workbench (docs/WORKBENCH.md). An HTTP server on 127.0.0.1 for one
// repository, over the engine calls the commands make; its pages and the JavaScript that draws
// them (web/assets/, three.js and highlight.js from Debian) are compiled into the binary.
//
// Every request must carry the access token: the ?token= of the printed URL (which becomes an
// HttpOnly SameSite=Strict cookie, and the page is reloaded without it), the cookie, or an
// X-Skl-Token header. The Host header must name the server (a DNS-rebinding page gets 403). A
// state-changing request is a POST of JSON whose Origin is the server's own (CSRF). Bad input is
// a 4xx with a JSON {"error", "hint"} and changes nothing.
//
// The HTTP library (cpp-httplib) stays inside web/*.cpp.
#pragma once

#include <functional>
#include <memory>
#include <string>

#include "engine/llm.h"
#include "engine/repo.h"
#include "repo_format/result.h"

namespace skl::web {

struct ServeOptions {
  std::string repo_dir;         // where the repository is looked for (as skl -C)
  engine::OpContext op;         // recorded with every change made from the page
  int port = 0;                 // 0: any free port
  std::string token;            // empty: a new random one
  std::function<void(const std::string&)> log;  // one line per request that failed; may be empty
  // The LLM settings, read when a teaching job starts (so a changed setting is used from the
  // next job on). Unset: the teaching actions that ask the LLM fail with an environment error.
  std::function<Result<engine::LlmConfig>()> llm_config;
};

class Workbench {
 public:
  // Binds 127.0.0.1:port and serves on a thread of its own. Errors: the port is taken
  // (environment), the directory is no skl repository.
  static Result<std::unique_ptr<Workbench>> start(ServeOptions options);
  ~Workbench();  // stops serving
  Workbench(const Workbench&) = delete;
  Workbench& operator=(const Workbench&) = delete;

  int port() const;
  const std::string& token() const;
  std::string url() const;  // http://127.0.0.1:PORT/?token=…
  void stop();

  struct Impl;

 private:
  explicit Workbench(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> m_impl;
};

// 32 random bytes from the kernel, as 64 hex digits.
std::string new_token();

}  // namespace skl::web
