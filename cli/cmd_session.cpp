// skl session list | switch ID: the teaching sessions of the repository, and going back to an
// open one after a later `skl teach` made another one current (SPEC §8).
#include "cli/commands.h"
#include "cli/common.h"
#include "engine/teach.h"
#include "repo_format/json_io.h"

namespace skl::cli {
namespace {

struct SessionOptions {
  std::string id;
  bool json = false;
};

int run_session_list(const SessionOptions& o) {
  auto repo = open_repo();
  if (!repo) return report(repo.error());
  auto list = engine::list_sessions(*repo);
  if (!list) return report(list.error());
  print_warnings(*repo);
  if (o.json) {
    format::Json arr = format::Json::array();
    for (const auto& s : *list)
      arr.push_back({{"id", s.id}, {"skill", s.skill}, {"instruction", s.instruction}, {"branch", s.branch},
                     {"status", s.status}, {"turns", s.turns}, {"current", s.current}, {"started", s.started_ms / 1000},
                     {"head", s.head}, {"ref", "refs/skl/sessions/" + s.id}});
    out_json(arr);
    return 0;
  }
  if (list->empty()) {
    note("no teaching sessions yet; start one with 'skl teach SKILL --task TEXT --scene SCENE'");
    return 0;
  }
  std::string text;
  bool c = globals().color_out;
  for (const auto& s : *list) {
    std::string turns = std::to_string(s.turns) + (s.turns == 1 ? " turn " : " turns");
    std::string status = s.status;
    status.resize(std::max<size_t>(status.size(), 9), ' ');
    text += std::string(s.current ? "* " : "  ") + colored(s.id, s.current ? "\033[32m" : "", c && s.current) + "  " + status +
            "  " + turns + "  " + s.skill + "  \"" + s.instruction + "\"" + (s.branch.empty() ? "" : "  (" + s.branch + ")") + "\n";
  }
  out(text);
  return 0;
}

int run_session_switch(const SessionOptions& o) {
  auto repo = open_repo();
  if (!repo) return report(repo.error());
  auto s = engine::switch_session(*repo, o.id);
  if (!s) return report(s.error());
  print_warnings(*repo);
  if (o.json) {
    out_json(format::Json{{"id", s->id}, {"skill", s->skill}, {"instruction", s->instruction},
                          {"turns", static_cast<int>(s->turns.size())}, {"status", s->status}});
    return 0;
  }
  out("session " + s->id + " is current: " + s->skill + ", \"" + s->instruction + "\", turn " +
      std::to_string(s->turns.size()) + "\n");
  note("continue with 'skl correct TEXT', 'skl retry', 'skl back N', 'skl accept' or 'skl abandon'");
  return 0;
}

}  // namespace

void setup_session(CLI::App& app) {
  auto* group = app.add_subcommand("session", "List teaching sessions, or make an open one current again");
  group->require_subcommand(1);
  auto lo = std::make_shared<SessionOptions>();
  auto* list = add_command(*group, "list", "List every teaching session: id, state, turns, skill and task (* the current one)",
                           lo, run_session_list);
  list->add_flag("--json", lo->json, "Print the sessions as JSON");
  auto so = std::make_shared<SessionOptions>();
  auto* sw = add_command(*group, "switch", "Make an open session current, so the turn commands act on it", so, run_session_switch);
  sw->add_option("ID", so->id, "The session ('skl session list' shows them)")->required();
  sw->add_flag("--json", so->json, "Print the session as JSON");
  sw->footer("Accepted and abandoned sessions cannot be continued; exit code 2 for them and for unknown ids.");
}

}  // namespace skl::cli
