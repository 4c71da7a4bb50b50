// skl index rebuild | dump: the SQLite projection of the history.
#include "cli/commands.h"
#include "cli/common.h"
#include "engine/fsck.h"

namespace skl::cli {
namespace {

struct IndexOptions {
  bool json = false;
};

int run_rebuild(const IndexOptions& o) {
  auto repo = open_repo();
  if (!repo) return report(repo.error());
  note("rebuilding the index from history...");
  auto r = engine::rebuild_index(*repo);
  if (!r) return report(r.error());
  print_warnings(*repo);
  if (o.json) out_json(format::Json{{"path", r->path}, {"commits", r->commits}});
  else out("Rebuilt " + r->path + " from " + std::to_string(r->commits) + " commits\n");
  return 0;
}

int run_dump(const IndexOptions&) {
  auto repo = open_repo();
  if (!repo) return report(repo.error());
  auto d = engine::dump_index(*repo);
  if (!d) return report(d.error());
  print_warnings(*repo);
  out(*d);
  return 0;
}

}  // namespace

void setup_index(CLI::App& app) {
  auto* idx = app.add_subcommand("index", "The SQLite index (a projection of history; safe to delete)");
  idx->require_subcommand(1);
  auto o = std::make_shared<IndexOptions>();
  auto* rb = add_command(*idx, "rebuild", "Recreate the index from history alone", o, run_rebuild);
  rb->add_flag("--json", o->json, "Print the result as JSON");
  add_command(*idx, "dump", "Print every row of the index (to compare two indexes)", o, run_dump);
}

}  // namespace skl::cli
