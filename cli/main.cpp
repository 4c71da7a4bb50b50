// skl — git for robot skills. Parses the command line and hands plain data to the engine.
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <unistd.h>

#include "cli/commands.h"
#include "cli/common.h"

#ifndef SKL_VERSION
#define SKL_VERSION "0.0.0"
#endif

int main(int argc, char** argv) {
  using namespace skl::cli;
  std::signal(SIGPIPE, SIG_IGN);  // a closed pipe is handled where we write
  if (!isatty(STDOUT_FILENO)) std::setvbuf(stdout, nullptr, _IOFBF, 1 << 16);

  Globals& g = globals();
  for (int i = 0; i < argc; ++i) g.command_line += (i ? " " : "") + std::string(i ? argv[i] : "skl");
  bool no_color = std::getenv("NO_COLOR") != nullptr;
  g.color_out = !no_color && isatty(STDOUT_FILENO);
  g.color_err = !no_color && isatty(STDERR_FILENO);

  CLI::App app{"skl - git for robot skills: teach, version, test and share the skills of a simulated robot arm", "skl"};
  app.set_version_flag("--version", std::string("skl ") + SKL_VERSION);
  app.add_option("-C", g.dir, "Run as if skl was started in DIR")->type_name("DIR");
  app.require_subcommand(1);
  app.fallthrough();
  app.footer("See 'skl COMMAND --help' or 'man skl-COMMAND' for one command.");
  setup_all(app);

  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::string what = e.what();
    std::fprintf(stderr, "error: %s\n", what.c_str());
    std::string cmd;
    for (const auto* sub : app.get_subcommands()) cmd = sub->get_name();
    std::fprintf(stderr, "hint: see 'skl %s--help'\n", cmd.empty() ? "" : (cmd + " ").c_str());
    return 2;
  } catch (const skl::Fatal& e) {
    std::fprintf(stderr, "fatal: %s\n", e.what());
    return 3;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "fatal: internal error: %s\n", e.what());
    return 3;
  }
  std::fflush(stdout);
  return exit_code();
}
