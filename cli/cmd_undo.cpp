// skl undo / skl redo: reverse the last operation, or re-apply the last undone one.
#include <map>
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

std::map<std::string, std::string> session_states(engine::Repo& repo) {
  std::map<std::string, std::string> states;
  if (auto all = engine::list_sessions(repo))
    for (const auto& s : *all) states[s.id] = s.status;
  return states;
}

// An undone accept or abandon opens its session again: with no other session current, it becomes
// the current one, so the turn commands and accept act on it as before. Returns its id, or "".
std::string reopen_session(engine::Repo& repo, const std::map<std::string, std::string>& before) {
  auto current = engine::load_session(repo);
  if (current && current->status == "open") {
    auto was = before.find(current->id);  // still named current from before its accept was redone
    return was != before.end() && was->second != "open" ? current->id : "";
  }
  auto all = engine::list_sessions(repo);
  if (!all) return "";
  for (auto it = all->rbegin(); it != all->rend(); ++it) {
    auto was = before.find(it->id);
    if (it->status != "open" || was == before.end() || was->second == "open") continue;
    if (engine::switch_session(repo, it->id)) return it->id;
  }
  return "";
}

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
  auto sessions = session_states(*repo);
  auto r = engine::undo(*repo);
  if (!r) return report(r.error());
  std::string reopened = reopen_session(*repo, sessions);
  print_warnings(*repo);
  return print_undo(*r, "Undid", o, reopened);
}

int run_redo(const UndoOptions& o) {
  auto repo = open_repo();
  if (!repo) return report(repo.error());
  auto sessions = session_states(*repo);
  auto r = engine::redo(*repo);
  if (!r) return report(r.error());
  std::string reopened = reopen_session(*repo, sessions);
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
