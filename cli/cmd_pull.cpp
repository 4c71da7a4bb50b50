// skl pull [REMOTE] [BRANCH]: fetch, then merge the remote's branch into the current one.
#include "cli/commands.h"
#include "cli/common.h"
#include "cli/transfer.h"
#include "engine/remote.h"
#include "repo_format/json_io.h"

namespace skl::cli {
namespace {

struct PullOptions {
  std::string remote, branch, message;
  bool quiet = false, json = false;
};

const char* outcome_name(engine::MergeResult::Outcome o) {
  using O = engine::MergeResult::Outcome;
  switch (o) {
    case O::up_to_date: return "up_to_date";
    case O::fast_forward: return "fast_forward";
    case O::merged: return "merged";
    case O::conflicts: return "conflicts";
  }
  return "unknown";
}

int run_pull(const PullOptions& o) {
  auto repo = open_repo();
  if (!repo) return report(repo.error());
  TransferReporter progress(o.quiet);
  auto r = engine::pull(*repo, o.remote, o.branch, o.message, progress.options());
  progress.finish();
  if (!r) return report(r.error());
  print_warnings(*repo);
  const auto& m = r->merge;
  using O = engine::MergeResult::Outcome;
  std::string theirs = r->merged_ref.rfind("refs/remotes/", 0) == 0 ? r->merged_ref.substr(13) : r->merged_ref;
  if (o.json) {
    format::Json updated = format::Json::array();
    for (const auto& u : r->fetch.updated)
      updated.push_back({{"ref", u.ref}, {"remote_ref", u.remote_ref}, {"before", u.before}, {"after", u.after}});
    format::Json conflicts = format::Json::array();
    for (const auto& c : m.conflicts) conflicts.push_back({{"name", c.skill}, {"reason", c.reason}});
    format::Json j = {{"remote", r->fetch.remote}, {"url", r->fetch.url}, {"fetched", updated},
                      {"merged_ref", r->merged_ref}, {"outcome", outcome_name(m.outcome)}, {"commit", m.commit},
                      {"theirs", m.theirs}, {"conflicts", conflicts}, {"changed_skills", m.changed_skills}};
    if (const auto& n = r->fetch.notes) j["notes"] = {{"ref", n->ref}, {"before", n->before}, {"after", n->after}};
    out_json(j);
    return m.outcome == O::conflicts ? 1 : 0;
  }
  std::string text;
  if (!r->fetch.updated.empty()) text += "From " + r->fetch.url + "\n";
  for (const auto& u : r->fetch.updated)
    text += "   " + (u.before.empty() ? std::string("(new)  ") : short_oid(u.before, 7)) + ".." + short_oid(u.after, 7) +
            "  " + u.ref.substr(u.ref.rfind("refs/remotes/", 0) == 0 ? 13 : 0) + "\n";
  if (const auto& n = r->fetch.notes)
    text += n->before.empty() ? "Test results of '" + r->fetch.remote + "' copied to " + n->ref + " (" + short_oid(n->after, 7) + ")\n"
                              : "Fast-forward " + n->ref + " to " + short_oid(n->after, 7) + " (test results of '" +
                                    r->fetch.remote + "')\n";
  switch (m.outcome) {
    case O::up_to_date: out(text + "Already up to date.\n"); return 0;
    case O::fast_forward: text += "Fast-forward to " + short_oid(m.commit, 7) + " (" + theirs + ")\n"; break;
    case O::merged: text += "Merged " + theirs + " as " + short_oid(m.commit, 7) + "\n"; break;
    case O::conflicts: {
      text += "Merge of " + theirs + " stopped: " + std::to_string(m.conflicts.size()) + " conflict" +
              (m.conflicts.size() == 1 ? "" : "s") + "; no branch was changed.\n";
      for (const auto& c : m.conflicts) text += "  conflict: " + c.skill + " (" + c.reason + ")\n";
      out(text);
      return report(Error::conflict(
          "pull stopped with conflicts in " + std::to_string(m.conflicts.size()) + " skill" + (m.conflicts.size() == 1 ? "" : "s"),
          "resolve each with 'skl edit " + m.conflicts.front().skill + "', then 'skl merge --continue'; or 'skl merge --abort'"));
    }
  }
  for (const auto& s : m.changed_skills) text += "  " + s + "\n";
  out(text);
  return 0;
}

}  // namespace

void setup_pull(CLI::App& app) {
  auto o = std::make_shared<PullOptions>();
  auto* cmd = add_command(app, "pull", "Fetch from a remote and merge its branch into the current one", o, run_pull);
  cmd->add_option("REMOTE", o->remote, "Remote to pull from (default: the current branch's upstream, else origin)");
  cmd->add_option("BRANCH", o->branch, "The remote's branch to merge (default: the upstream, else the current branch's name)");
  cmd->add_option("-m,--message", o->message, "Text for the merge commit's body")->type_name("TEXT")->check(utf8_text());
  cmd->add_flag("-q,--quiet", o->quiet, "Print no progress");
  cmd->add_flag("--json", o->json, "Print the outcome as JSON");
  cmd->footer(
      "A fast-forward when possible, else a merge commit. A skill changed on both sides stops the merge as "
      "'skl merge' does: nothing changes until 'skl merge --continue' or 'skl merge --abort'. Exit code 1 on conflicts. "
      "The remote's test results (refs/notes/skl-tests) come along as 'skl fetch' brings them. History with an "
      "unsafe path (an entry '..' or '.git', a symbolic link, ...; see docs/SECURITY.md) is refused: exit code 2, "
      "nothing changed.");
}

}  // namespace skl::cli
