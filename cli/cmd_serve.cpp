// skl serve: the web workbench for this repository on 127.0.0.1 (web/, docs/WORKBENCH.md).
#include <signal.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <memory>
#include <string>

#include "cli/commands.h"
#include "cli/common.h"
#include "cli/settings.h"
#include "web/server.h"

namespace skl::cli {
namespace {

struct ServeOptions {
  int port = 0;
  bool no_open = false;
};

// Opens the URL in the user's browser when there is a desktop to show it on; quietly nothing
// otherwise (the URL is printed either way).
void open_browser(const std::string& url) {
  if (!std::getenv("DISPLAY") && !std::getenv("WAYLAND_DISPLAY")) return;
  pid_t pid = fork();
  if (pid != 0) return;
  setsid();
  execlp("xdg-open", "xdg-open", url.c_str(), static_cast<char*>(nullptr));
  _exit(127);
}

}  // namespace

int serve_workbench(const std::string& dir, int port, bool open) {
  // Ctrl-C and SIGTERM end the server: wait for them on this thread, serve on the server's.
  sigset_t stop_set;
  sigemptyset(&stop_set);
  sigaddset(&stop_set, SIGINT);
  sigaddset(&stop_set, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &stop_set, nullptr);
  signal(SIGCHLD, SIG_IGN);  // the browser opener is not waited for
  web::ServeOptions so;
  so.repo_dir = dir;
  so.op = op_context();
  so.port = port;
  so.log = [](const std::string& line) { warn(line); };
  so.llm_config = [] { return llm_config(); };
  auto wb = web::Workbench::start(so);
  if (!wb) return report(wb.error());
  out("skl workbench for " + std::string((*wb)->url()) + "\n");
  std::fflush(stdout);  // a script waiting for the URL reads it now
  note("serving on 127.0.0.1:" + std::to_string((*wb)->port()) + " until Ctrl-C; the URL carries the access token");
  if (open) open_browser((*wb)->url());
  int sig = 0;
  sigwait(&stop_set, &sig);
  (*wb)->stop();
  note("stopped");
  return 0;
}

namespace {
int run_serve(const ServeOptions& o) { return serve_workbench(globals().dir, o.port, !o.no_open); }
}  // namespace

void setup_serve(CLI::App& app) {
  auto o = std::make_shared<ServeOptions>();
  auto* cmd = add_command(app, "serve", "Open the web workbench for this repository (on 127.0.0.1, with an access token)", o, run_serve);
  cmd->add_option("--port", o->port, "Listen on this port (default: any free one)")->type_name("N")->check(CLI::Range(0, 65535));
  cmd->add_flag("--no-open", o->no_open, "Print the URL only; do not open a browser");
}

}  // namespace skl::cli
