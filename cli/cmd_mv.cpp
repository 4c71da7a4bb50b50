// skl mv OLD NEW: rename a skill; its id, and so its history, stay.
#include "cli/commands.h"
#include "cli/common.h"
#include "engine/skills.h"

namespace skl::cli {
namespace {

struct MvOptions {
  std::string old_name, new_name, message;
  bool json = false;
};

int run_mv(const MvOptions& o) {
  auto repo = open_repo();
  if (!repo) return report(repo.error());
  auto r = engine::move_skill(*repo, o.old_name, o.new_name, o.message);
  if (!r) return report(r.error());
  print_warnings(*repo);
  if (o.json) out_json(format::Json{{"commit", r->commit}, {"subject", r->subject}});
  else out("[" + short_oid(r->commit, 7) + "] " + r->subject + "\n");
  return 0;
}

}  // namespace

void setup_mv(CLI::App& app) {
  auto o = std::make_shared<MvOptions>();
  auto* cmd = add_command(app, "mv", "Rename a skill (its id and history stay)", o, run_mv);
  cmd->add_option("OLD", o->old_name, "Current name")->required();
  cmd->add_option("NEW", o->new_name, "New name (a Python identifier)")->required();
  cmd->add_option("-m,--message", o->message, "Why (the commit body)")->type_name("TEXT")->check(utf8_text());
  cmd->add_flag("--json", o->json, "Print the new commit as JSON");
}

}  // namespace skl::cli
