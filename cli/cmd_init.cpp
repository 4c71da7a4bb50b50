// skl init [DIR]: a new skill repository.
#include "cli/commands.h"
#include "cli/common.h"

namespace skl::cli {
namespace {

struct InitOptions {
  std::string dir = ".";
  bool json = false;
};

int run_init(const InitOptions& o) {
  // As git: with -C A, a relative DIR is inside A.
  std::string dir = o.dir;
  if (globals().dir != "." && !dir.empty() && dir[0] != '/') dir = globals().dir + "/" + dir;
  auto repo = engine::Repo::init(dir, op_context());
  if (!repo) return report(repo.error());
  print_warnings(*repo);
  if (o.json) out_json(format::Json{{"git_dir", repo->git_dir()}, {"workdir", repo->workdir()}});
  else out("Initialized empty skill repository in " + repo->git_dir() + "\n");
  return 0;
}

}  // namespace

void setup_init(CLI::App& app) {
  auto o = std::make_shared<InitOptions>();
  auto* cmd = add_command(app, "init", "Create a skill repository", o, run_init);
  cmd->add_option("DIR", o->dir, "Directory to create it in (default: the current one)");
  cmd->add_flag("--json", o->json, "Print the paths as JSON");
}

}  // namespace skl::cli
