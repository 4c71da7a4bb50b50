// skl branch [NAME [START]] | -d NAME: list, create or delete branches.
#include "cli/commands.h"
#include "cli/common.h"
#include "engine/merge.h"
#include "repo_format/json_io.h"

namespace skl::cli {
namespace {

struct BranchOptions {
  std::string name, start, del, force_del;
  bool json = false;
};

int run_branch(const BranchOptions& o) {
  auto repo = open_repo();
  if (!repo) return report(repo.error());
  if (!o.del.empty() || !o.force_del.empty()) {
    std::string name = o.del.empty() ? o.force_del : o.del;
    auto list = engine::list_branches(*repo);
    std::string tip;
    if (list)
      for (const auto& b : *list)
        if (b.name == name) tip = b.commit;
    auto st = engine::delete_branch(*repo, name, !o.force_del.empty());
    if (!st) return report(st.error());
    print_warnings(*repo);
    out("Deleted branch " + name + " (was " + short_oid(tip, 7) + ")\n");
    return 0;
  }
  if (!o.name.empty()) {
    auto b = engine::create_branch(*repo, o.name, o.start);
    if (!b) return report(b.error());
    print_warnings(*repo);
    if (o.json) out_json({{"name", b->name}, {"commit", b->commit}});
    else out("Created branch " + b->name + " at " + short_oid(b->commit, 7) + " " + b->subject + "\n");
    return 0;
  }
  auto list = engine::list_branches(*repo);
  if (!list) return report(list.error());
  if (o.json) {
    format::Json arr = format::Json::array();
    for (const auto& b : *list)
      arr.push_back({{"name", b.name}, {"commit", b.commit}, {"subject", b.subject}, {"current", b.current}});
    out_json(arr);
    return 0;
  }
  size_t w = 0;
  for (const auto& b : *list) w = std::max(w, b.name.size());
  std::string text;
  for (const auto& b : *list) {
    std::string name = b.name + std::string(w - b.name.size(), ' ');
    text += (b.current ? "* " + colored(name, "\033[32m", globals().color_out) : "  " + name) + " " +
            short_oid(b.commit, 7) + " " + b.subject + "\n";
  }
  out(text);
  return 0;
}

}  // namespace

void setup_branch(CLI::App& app) {
  auto o = std::make_shared<BranchOptions>();
  auto* cmd = add_command(app, "branch", "List, create or delete branches", o, run_branch);
  cmd->add_option("NAME", o->name, "Create a branch with this name");
  cmd->add_option("START", o->start, "Where the new branch starts (default: HEAD)");
  auto* d = cmd->add_option("-d,--delete", o->del, "Delete a branch that is merged into the current one")->type_name("NAME");
  auto* D = cmd->add_option("-D", o->force_del, "Delete a branch even if it is not merged")->type_name("NAME");
  d->excludes(D);
  cmd->add_flag("--json", o->json, "Print the branches as JSON");
}

}  // namespace skl::cli
