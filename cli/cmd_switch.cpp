// skl switch NAME: check a branch out.
#include "cli/commands.h"
#include "cli/common.h"
#include "engine/merge.h"

namespace skl::cli {
namespace {

struct SwitchOptions {
  std::string name;
  bool create = false;
};

int run_switch(const SwitchOptions& o) {
  auto repo = open_repo();
  if (!repo) return report(repo.error());
  auto b = engine::switch_branch(*repo, o.name, o.create);
  if (!b) return report(b.error());
  print_warnings(*repo);
  out(std::string(o.create ? "Switched to a new branch '" : "Switched to branch '") + b->name + "'\n");
  return 0;
}

}  // namespace

void setup_switch(CLI::App& app) {
  auto o = std::make_shared<SwitchOptions>();
  auto* cmd = add_command(app, "switch", "Switch to a branch (the working tree follows)", o, run_switch);
  cmd->add_option("NAME", o->name, "Branch to switch to")->required();
  cmd->add_flag("-c,--create", o->create, "Create the branch at HEAD first");
}

}  // namespace skl::cli
