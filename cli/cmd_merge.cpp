// skl merge NAME | --continue | --abort.
#include "cli/commands.h"
#include "cli/common.h"
#include "engine/merge.h"
#include "repo_format/json_io.h"

namespace skl::cli {
namespace {

struct MergeOptions {
  std::string rev, message;
  bool cont = false, abort = false, no_ff = false, json = false;
};

int print_result(const engine::MergeResult& r, const MergeOptions& o) {
  using O = engine::MergeResult::Outcome;
  if (o.json) {
    const char* names[] = {"up_to_date", "fast_forward", "merged", "conflicts"};
    format::Json conflicts = format::Json::array();
    for (const auto& c : r.conflicts) conflicts.push_back({{"name", c.skill}, {"reason", c.reason}});
    out_json({{"outcome", names[static_cast<int>(r.outcome)]}, {"commit", r.commit}, {"theirs", r.theirs},
              {"conflicts", conflicts}, {"changed_skills", r.changed_skills}});
    return r.outcome == O::conflicts ? 1 : 0;
  }
  switch (r.outcome) {
    case O::up_to_date: out("Already up to date.\n"); return 0;
    case O::fast_forward: out("Fast-forward to " + short_oid(r.commit, 7) + "\n"); break;
    case O::merged: out("Merged as " + short_oid(r.commit, 7) + "\n"); break;
    case O::conflicts: {
      std::string text = "Merge stopped: " + std::to_string(r.conflicts.size()) + " conflict" +
                         (r.conflicts.size() == 1 ? "" : "s") + "; no branch was changed.\n";
      for (const auto& c : r.conflicts) text += "  conflict: " + c.skill + " (" + c.reason + ")\n";
      out(text);
      Error e = Error::conflict("merge stopped with conflicts in " + std::to_string(r.conflicts.size()) + " skill" +
                                    (r.conflicts.size() == 1 ? "" : "s"),
                                "resolve each with 'skl edit " + r.conflicts.front().skill +
                                    "', then 'skl merge --continue'; or 'skl merge --abort'");
      return report(e);
    }
  }
  for (const auto& s : r.changed_skills) out("  " + s + "\n");
  return 0;
}

int run_merge(const MergeOptions& o) {
  if (o.cont + o.abort + !o.rev.empty() != 1)
    return report(Error::invalid("give a branch to merge, or one of --continue and --abort"));
  auto repo = open_repo();
  if (!repo) return report(repo.error());
  if (o.abort) {
    auto st = engine::merge_abort(*repo);
    if (!st) return report(st.error());
    out("Merge aborted; nothing was changed.\n");
    return 0;
  }
  auto r = o.cont ? engine::merge_continue(*repo, o.message) : engine::merge(*repo, o.rev, o.message, o.no_ff);
  if (!r) return report(r.error());
  print_warnings(*repo);
  return print_result(*r, o);
}

}  // namespace

void setup_merge(CLI::App& app) {
  auto o = std::make_shared<MergeOptions>();
  auto* cmd = add_command(app, "merge", "Merge a branch into the current one; conflicts stop it", o, run_merge);
  cmd->add_option("NAME", o->rev, "Branch (or commit) to merge");
  cmd->add_flag("--continue", o->cont, "Finish a merge whose conflicts are all resolved");
  cmd->add_flag("--abort", o->abort, "Abandon a merge in progress (nothing was changed)");
  cmd->add_flag("--no-ff", o->no_ff, "Create a merge commit even when a fast-forward is possible");
  cmd->add_option("-m,--message", o->message, "Text for the merge commit's body")->type_name("TEXT")->check(utf8_text());
  cmd->add_flag("--json", o->json, "Print the outcome as JSON");
}

}  // namespace skl::cli
