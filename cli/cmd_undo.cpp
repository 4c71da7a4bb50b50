// skl undo / skl redo: reverse the last operation, or re-apply the last undone one.
#include <string>

#include "cli/commands.h"
#include "cli/common.h"
#include "engine/oplog.h"
#include "engine/teach.h"
#include "repo_format/json_io.h"

namespace skl::cli {
namespace {

struct UndoOptions {
  bool json = false;
};

int print_undo(const engine::UndoResult& r, const char* verb, const UndoOptions& o, const std::string& reopened) {
  if (o.json) {
    format::Json changes = format::Json::array();
    for (const auto& c : r.changes) changes.push_back({{"ref", c.ref}, {"before", c.before}, {"after", c.after}});
    format::Json j = {{"operation", r.undone.id}, {"description", r.undone.description}, {"changes", changes}};
    if (!reopened.empty()) j["session_reopened"] = reopened;
    out_json(j);
    return 0;
  }
  std::string text = std::string(verb) + " operation " + short_oid(r.undone.id, 12) + ": " + r.undone.description + "\n";
  for (const auto& ch : r.changes)
    text += "  " + ch.ref + ": " + (ch.before.empty() ? "(none)" : short_oid(ch.before, 7)) + " -> " +
            (ch.after.empty() ? "(deleted)" : short_oid(ch.after, 7)) + "\n";
  if (!reopened.empty())
    text += "Session " + reopened + " is open again and current ('skl status' shows its turns).\n";
  out(text);
  return 0;
}

int run_undo(const UndoOptions& o) {
  auto repo = open_repo();
  if (!repo) return report(repo.error());
  auto r = engine::undo_reopening(*repo);
  if (!r) return report(r.error());
  std::string reopened = r->session_reopened;
  print_warnings(*repo);
  return print_undo(*r, "Undid", o, reopened);
}

int run_redo(const UndoOptions& o) {
  auto repo = open_repo();
  if (!repo) return report(repo.error());
  auto r = engine::redo_reopening(*repo);
  if (!r) return report(r.error());
  std::string reopened = r->session_reopened;
  print_warnings(*repo);
  return print_undo(*r, "Redid", o, reopened);
}

}  // namespace

void setup_undo(CLI::App& app) {
  auto o = std::make_shared<UndoOptions>();
  auto* cmd = add_command(app, "undo", "Undo the last operation (repeat to go further back)", o, run_undo);
  cmd->add_flag("--json", o->json, "Print what was undone as JSON");
}

void setup_redo(CLI::App& app) {
  auto o = std::make_shared<UndoOptions>();
  auto* cmd = add_command(app, "redo", "Re-apply the operation the last undo reversed", o, run_redo);
  cmd->add_flag("--json", o->json, "Print what was redone as JSON");
}

}  // namespace skl::cli
