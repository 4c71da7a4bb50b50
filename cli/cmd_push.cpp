// skl push [REMOTE] [BRANCH] [-u]: send a branch to the same name on a remote.
#include "cli/commands.h"
#include "cli/common.h"
#include "cli/transfer.h"
#include "engine/remote.h"
#include "repo_format/json_io.h"

namespace skl::cli {
namespace {

struct PushOptions {
  std::string remote, branch;
  bool set_upstream = false, quiet = false, json = false;
};

int run_push(const PushOptions& o) {
  auto repo = open_repo();
  if (!repo) return report(repo.error());
  TransferReporter progress(o.quiet, /*server_lines_always=*/true);
  auto r = engine::push(*repo, o.remote, o.branch, o.set_upstream, progress.options());
  progress.finish();
  if (!r) return report(r.error());
  print_warnings(*repo);
  bool notes_pushed = r->notes && r->notes->pushed;
  if (o.json) {
    format::Json j = {{"remote", r->remote}, {"url", r->url}, {"branch", r->branch}, {"remote_ref", r->remote_ref},
                      {"before", r->before}, {"after", r->after}, {"up_to_date", r->up_to_date},
                      {"upstream_set", r->upstream_set}};
    if (r->notes) j["notes"] = {{"before", r->notes->before}, {"after", r->notes->after}, {"pushed", r->notes->pushed}};
    out_json(j);
    return 0;
  }
  std::string text;
  if (r->up_to_date && !notes_pushed) {
    text = "Everything up to date ('" + r->branch + "' on '" + r->remote + "' is at " + short_oid(r->after, 7) + ")\n";
  } else {
    std::string dst = r->remote_ref.substr(11);
    text = "To " + r->url + "\n";
    if (!r->up_to_date)
      text += r->before.empty() ? " * [new branch]      " + r->branch + " -> " + dst + "\n"
                                : "   " + short_oid(r->before, 7) + ".." + short_oid(r->after, 7) + "  " + r->branch + " -> " + dst + "\n";
    if (notes_pushed) {
      const std::string notes_ref = "refs/notes/skl-tests";
      text += r->notes->before.empty() ? " * [new reference]   " + notes_ref + " -> " + notes_ref + "\n"
                                       : "   " + short_oid(r->notes->before, 7) + ".." + short_oid(r->notes->after, 7) + "  " +
                                             notes_ref + " -> " + notes_ref + "\n";
    }
  }
  if (r->upstream_set) text += "Branch '" + r->branch + "' now tracks '" + r->remote + "/" + r->remote_ref.substr(11) + "'\n";
  out(text);
  return 0;
}

}  // namespace

void setup_push(CLI::App& app) {
  auto o = std::make_shared<PushOptions>();
  auto* cmd = add_command(app, "push", "Send a branch to a remote (the same branch name there)", o, run_push);
  cmd->add_option("REMOTE", o->remote, "Remote to push to (default: the current branch's upstream, else origin)");
  cmd->add_option("BRANCH", o->branch, "Local branch to push (default: the current one)");
  cmd->add_flag("-u,--set-upstream", o->set_upstream, "Make the branch track the remote branch (for pull and push)");
  cmd->add_flag("-q,--quiet", o->quiet, "Print no progress");
  cmd->add_flag("--json", o->json, "Print the result as JSON");
  cmd->footer(
      "Only fast-forwards are pushed: when the remote has commits that are not here, run 'skl pull' first. "
      "A push the server refuses (a hook) is reported as rejected, with exit code 1. The test results of "
      "'skl test --record' (refs/notes/skl-tests) go along when they are a fast-forward of the remote's; "
      "otherwise the branch is still pushed and a warning says how to combine them.");
}

}  // namespace skl::cli
