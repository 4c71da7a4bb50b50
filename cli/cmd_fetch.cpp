// skl fetch [REMOTE]: bring the remote's branches into refs/remotes/REMOTE/*.
#include "cli/commands.h"
#include "cli/common.h"
#include "cli/transfer.h"
#include "engine/remote.h"
#include "repo_format/json_io.h"

namespace skl::cli {
namespace {

struct FetchOptions {
  std::string remote;
  bool quiet = false, json = false;
};

std::string short_ref(const std::string& ref) {
  for (const char* p : {"refs/heads/", "refs/remotes/", "refs/tags/"})
    if (ref.rfind(p, 0) == 0) return ref.substr(std::string(p).size());
  return ref;
}

int run_fetch(const FetchOptions& o) {
  auto repo = open_repo();
  if (!repo) return report(repo.error());
  TransferReporter progress(o.quiet);
  auto r = engine::fetch(*repo, o.remote, progress.options());
  progress.finish();
  if (!r) return report(r.error());
  print_warnings(*repo);
  if (o.json) {
    format::Json updated = format::Json::array();
    for (const auto& u : r->updated)
      updated.push_back({{"ref", u.ref}, {"remote_ref", u.remote_ref}, {"before", u.before}, {"after", u.after}});
    format::Json j = {{"remote", r->remote}, {"url", r->url}, {"updated", updated}, {"objects", r->objects}};
    if (r->notes) j["notes"] = {{"ref", r->notes->ref}, {"before", r->notes->before}, {"after", r->notes->after}};
    out_json(j);
    return 0;
  }
  if (r->updated.empty() && !r->notes) {
    out("Already up to date with '" + r->remote + "'\n");
    return 0;
  }
  std::string text;
  if (!r->updated.empty()) text = "From " + r->url + "\n";
  for (const auto& u : r->updated) {
    std::string range = !u.before.empty() ? "   " + short_oid(u.before, 7) + ".." + short_oid(u.after, 7) + "  "
                        : u.remote_ref.rfind("refs/heads/", 0) == 0 ? " * [new branch]     "
                                                                     : " * [new ref]        ";
    text += range + " " + short_ref(u.remote_ref) + " -> " + short_ref(u.ref) + "\n";
  }
  if (const auto& n = r->notes)
    text += n->before.empty() ? "Test results of '" + r->remote + "' copied to " + n->ref + " (" + short_oid(n->after, 7) + ")\n"
                              : "Fast-forward " + n->ref + " to " + short_oid(n->after, 7) + " (test results of '" + r->remote + "')\n";
  out(text);
  return 0;
}

}  // namespace

void setup_fetch(CLI::App& app) {
  auto o = std::make_shared<FetchOptions>();
  auto* cmd = add_command(app, "fetch", "Download branches from a remote into remote-tracking branches", o, run_fetch);
  cmd->add_option("REMOTE", o->remote, "Remote to fetch from (default: the current branch's upstream, else origin)");
  cmd->add_flag("-q,--quiet", o->quiet, "Print no progress");
  cmd->add_flag("--json", o->json, "Print the updated refs as JSON");
  cmd->footer(
      "Local branches are not changed; 'skl pull' also merges. The remote's test results (refs/notes/skl-tests) "
      "are fetched into refs/notes/remotes/REMOTE/skl-tests, and refs/notes/skl-tests follows when that is a "
      "fast-forward. The update is one operation in 'skl op log'. History with an unsafe path (an entry '..' or "
      "'.git', a symbolic link, ...; see docs/SECURITY.md) is refused whole: exit code 2, nothing recorded.");
}

}  // namespace skl::cli
