// skl fsck: objects, records and index checked against history.
#include "cli/commands.h"
#include "cli/common.h"
#include "engine/fsck.h"
#include "repo_format/json_io.h"

namespace skl::cli {
namespace {

struct FsckOptions {
  bool json = false;
};

int run_fsck(const FsckOptions& o) {
  auto repo = open_repo();
  if (!repo) return report(repo.error());
  note("checking objects, records and the index...");
  auto r = engine::fsck(*repo);
  if (!r) return report(r.error());
  print_warnings(*repo);
  if (o.json) {
    out_json({{"commits", r->commits}, {"trees", r->trees}, {"blobs", r->blobs},
              {"problems", r->problems}, {"index_rebuilt", r->index_rebuilt}});
    return r->problems.empty() ? 0 : 1;
  }
  std::string text = "checked " + std::to_string(r->commits) + " commits, " + std::to_string(r->trees) + " trees, " +
                     std::to_string(r->blobs) + " blobs\n";
  for (const auto& p : r->problems) text += "problem: " + p + "\n";
  if (r->index_rebuilt) text += "the index did not match history; it was rebuilt\n";
  text += r->problems.empty() ? "no problems found\n" : std::to_string(r->problems.size()) + " problem(s) found\n";
  out(text);
  return r->problems.empty() ? 0 : 1;
}

}  // namespace

void setup_fsck(CLI::App& app) {
  auto o = std::make_shared<FsckOptions>();
  auto* cmd = add_command(app, "fsck", "Check objects, records and the index against history", o, run_fsck);
  cmd->add_flag("--json", o->json, "Print the report as JSON");
  cmd->footer("Also reports every commit whose tree has an unsafe path (an entry '..' or '.git', a symbolic link, "
              "...; see docs/SECURITY.md). Exit code 1 when problems were found.");
}

}  // namespace skl::cli
