// skl rm NAME: remove a skill from the branch (its history stays; 'skl revert NAME' restores it).
#include "cli/commands.h"
#include "cli/common.h"
#include "engine/skills.h"

namespace skl::cli {
namespace {

struct RmOptions {
  std::string name, message;
  bool json = false;
};

int run_rm(const RmOptions& o) {
  auto repo = open_repo();
  if (!repo) return report(repo.error());
  auto r = engine::remove_skill(*repo, o.name, o.message);
  if (!r) return report(r.error());
  print_warnings(*repo);
  if (o.json) out_json(format::Json{{"commit", r->commit}, {"subject", r->subject}});
  else out("[" + short_oid(r->commit, 7) + "] " + r->subject + "\n");
  return 0;
}

}  // namespace

void setup_rm(CLI::App& app) {
  auto o = std::make_shared<RmOptions>();
  auto* cmd = add_command(app, "rm", "Remove a skill (history keeps it; revert restores it)", o, run_rm);
  cmd->add_option("NAME", o->name, "Skill to remove")->required();
  cmd->add_option("-m,--message", o->message, "Why (the commit body)")->type_name("TEXT")->check(utf8_text());
  cmd->add_flag("--json", o->json, "Print the new commit as JSON");
}

}  // namespace skl::cli
