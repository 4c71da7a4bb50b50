// skl propose NAME --header FILE: a new skill from a header and docstring written by hand.
#include "cli/commands.h"
#include "cli/common.h"
#include "engine/skills.h"

namespace skl::cli {
namespace {

struct ProposeOptions {
  std::string name, header, message;
  bool json = false;
};

int run_propose(const ProposeOptions& o) {
  auto repo = open_repo();
  if (!repo) return report(repo.error());
  auto text = read_input_file(o.header);
  if (!text) return report(text.error());
  auto r = engine::propose_skill(*repo, o.name, *text, o.message);
  if (!r) return report(r.error());
  print_warnings(*repo);
  if (o.json) out("{\"commit\": \"" + r->commit + "\", \"subject\": \"" + json_escape(r->subject) + "\"}\n");
  else out("[" + short_oid(r->commit, 7) + "] " + r->subject + "\n");
  return 0;
}

}  // namespace

void setup_propose(CLI::App& app) {
  auto o = std::make_shared<ProposeOptions>();
  auto* cmd = add_command(app, "propose", "Propose a new skill from a header and docstring", o, run_propose);
  cmd->add_option("NAME", o->name, "Skill name (a Python identifier)")->required();
  cmd->add_option("--header", o->header, "File with the def line and docstring ('-' = stdin)")->required()->type_name("FILE");
  cmd->add_option("-m,--message", o->message, "Why this skill is proposed (the commit body)")->type_name("TEXT");
  cmd->add_flag("--json", o->json, "Print the new commit as JSON");
}

}  // namespace skl::cli
