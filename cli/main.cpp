// skl — git for robot skills. Parses the command line and hands plain data to the engine.
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <unistd.h>

#include "cli/commands.h"
#include "cli/common.h"
#include "engine/llm.h"

#ifndef SKL_VERSION
#define SKL_VERSION "0.0.0"
#endif

namespace {

// CLI11's messages in git's style (SPEC §3): lowercase, the offending word quoted.
std::string parse_error_message(const CLI::App& app, const CLI::ParseError& e, int argc, char** argv) {
  std::string what = e.what();
  if (app.get_subcommands().empty()) {
    // The first word that is not a global option names the command.
    for (int i = 1; i < argc; ++i) {
      std::string a = argv[i];
      if (a == "-C") {
        ++i;
        continue;
      }
      if (a == "-h" || a == "--help" || a == "--version" || a.rfind("-C", 0) == 0) continue;
      if (!a.empty() && a[0] == '-') return "unknown option '" + a + "'";
      auto named = app.get_subcommands([&](const CLI::App* sub) { return sub->check_name(a); });
      if (named.empty()) return "unknown command '" + a + "'";
      break;
    }
    if (dynamic_cast<const CLI::RequiredError*>(&e)) return "no command given";
  }
  if (dynamic_cast<const CLI::ExtrasError*>(&e)) {
    // "The following argument(s) was/were not expected: a b"
    std::string args = what.substr(what.find(": ") + 2);
    std::string first = args.substr(0, args.find(' '));
    return (first.rfind("-", 0) == 0 ? "unknown option '" : "unexpected argument '") + first + "'";
  }
  if (!what.empty() && what[0] >= 'A' && what[0] <= 'Z' && !(what.size() > 1 && what[1] >= 'A' && what[1] <= 'Z'))
    what[0] = static_cast<char>(what[0] - 'A' + 'a');
  return what;
}

}  // namespace

int main(int argc, char** argv) {
  using namespace skl::cli;
  std::signal(SIGPIPE, SIG_IGN);  // a closed pipe is handled where we write
  if (!isatty(STDOUT_FILENO)) std::setvbuf(stdout, nullptr, _IOFBF, 1 << 16);

  Globals& g = globals();
  // For the operation log (a JSON record): an argument that is not UTF-8 (a file name may be any
  // bytes) is recorded with those bytes as \xNN.
  for (int i = 0; i < argc; ++i) {
    std::string_view a = i ? argv[i] : "skl";
    if (i) g.command_line += ' ';
    for (size_t k = 0; k < a.size();) {
      size_t n = skl::format::utf8_length(a, k);
      if (n == 0) {
        char b[8];
        std::snprintf(b, sizeof b, "\\x%02x", static_cast<unsigned char>(a[k]));
        g.command_line += b;
        ++k;
      } else {
        g.command_line.append(a, k, n);
        k += n;
      }
    }
  }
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
  if (argc >= 2 && std::string(argv[1]) == "__complete") {
    int rc = run_complete(app, std::vector<std::string>(argv + 2, argv + argc));
    std::fflush(stdout);
    return rc;
  }

  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::string cmd;
    for (const auto* sub : app.get_subcommands()) cmd = sub->get_name();
    std::string what = parse_error_message(app, e, argc, argv);
    report(skl::Error::invalid(what, "see 'skl " + (cmd.empty() ? "" : cmd + " ") + "--help'"));
    return 2;
  } catch (const skl::Fatal& e) {
    note(std::string("fatal: ") + e.what());
    return 3;
  } catch (const std::exception& e) {
    note(std::string("fatal: internal error: ") + e.what());
    return 3;
  }
  std::fflush(stdout);
  // Ctrl-C ended an LLM call (and with it the command): the shell's convention, 128 + SIGINT,
  // whatever the command made of the error.
  if (exit_code() != 0 && skl::engine::llm_interrupt_flag().load()) return 130;
  return exit_code();
}
