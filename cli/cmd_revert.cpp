// skl revert SKILL[@REV]: a new commit restoring an earlier version (history is never rewritten).
#include "cli/commands.h"
#include "cli/common.h"
#include "engine/skills.h"

namespace skl::cli {
namespace {

struct RevertOptions {
  std::string target, message;
  bool json = false;
};

int run_revert(const RevertOptions& o) {
  auto ref = engine::parse_skill_ref(o.target);
  if (!ref) return report(ref.error());
  auto repo = open_repo();
  if (!repo) return report(repo.error());
  auto r = engine::revert_skill(*repo, *ref, o.message);
  if (!r) return report(r.error());
  print_warnings(*repo);
  if (o.json) out_json(format::Json{{"commit", r->commit}, {"subject", r->subject}});
  else out("[" + short_oid(r->commit, 7) + "] " + r->subject + "\n");
  return 0;
}

}  // namespace

void setup_revert(CLI::App& app) {
  auto o = std::make_shared<RevertOptions>();
  auto* cmd = add_command(app, "revert", "Restore an earlier version of a skill as a new commit", o, run_revert);
  cmd->add_option("SKILL[@REV]", o->target, "Skill and the version to restore (default: the previous version)")->required();
  cmd->add_option("-m,--message", o->message, "Why (the commit body)")->type_name("TEXT")->check(utf8_text());
  cmd->add_flag("--json", o->json, "Print the new commit as JSON");
}

}  // namespace skl::cli
