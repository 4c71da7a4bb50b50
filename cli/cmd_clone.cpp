// skl clone URL [DIR]: copy a skill repository (local path, file://, git://, http(s)://, ssh://).
#include "cli/commands.h"
#include "cli/common.h"
#include "cli/transfer.h"
#include "engine/remote.h"
#include "repo_format/json_io.h"

namespace skl::cli {
namespace {

struct CloneOptions {
  std::string url, dir;
  bool quiet = false, json = false;
};

int run_clone(const CloneOptions& o) {
  std::string dir = o.dir;
  if (dir.empty()) dir = engine::default_clone_dir(o.url);
  if (!dir.empty() && globals().dir != ".") dir = (std::filesystem::path(globals().dir) / dir).string();
  std::string url = normalize_url(o.url);
  if (!o.quiet && !o.json) note("Cloning into '" + (o.dir.empty() ? engine::default_clone_dir(o.url) : o.dir) + "'...");
  TransferReporter progress(o.quiet);
  auto r = engine::clone(url, dir, op_context(), progress.options());
  progress.finish();
  if (!r) return report(r.error());
  for (const auto& w : r->warnings) warn(w.message, w.hint);
  if (o.json) {
    format::Json j = {{"dir", r->dir}, {"url", r->url}, {"branch", r->branch}, {"head", r->head}, {"objects", r->objects}};
    if (!r->notes.empty()) j["notes"] = r->notes;
    out_json(j);
    return 0;
  }
  std::string text = "Cloned " + r->url + " into " + r->dir + " (branch " + r->branch + " at " + short_oid(r->head, 7) + ")\n";
  if (!r->notes.empty()) text += "Test results copied to refs/notes/skl-tests (" + short_oid(r->notes, 7) + ")\n";
  out(text);
  return 0;
}

}  // namespace

void setup_clone(CLI::App& app) {
  auto o = std::make_shared<CloneOptions>();
  auto* cmd = add_command(app, "clone", "Copy a skill repository into a new directory", o, run_clone);
  cmd->add_option("URL", o->url, "Where to clone from: a path, file://, git://, http(s):// or ssh:// URL")->required();
  cmd->add_option("DIR", o->dir, "Directory to create (default: the URL's last part without .git)");
  cmd->add_flag("-q,--quiet", o->quiet, "Print no progress");
  cmd->add_flag("--json", o->json, "Print the result as JSON");
  cmd->footer(
      "The remote is recorded as 'origin' and the checked-out branch tracks it. A repository without skl.json "
      "at HEAD, or whose history has an unsafe path (an entry '..' or '.git', a symbolic link, ...; see "
      "docs/SECURITY.md), is refused and no directory is left behind. The remote's test results (refs/notes/skl-tests) "
      "are copied too. ssh:// uses keys from ssh-agent or ~/.ssh/id_ed25519 "
      "(or id_ecdsa) and checks the host against the plain entries of ~/.ssh/known_hosts.");
}

}  // namespace skl::cli
