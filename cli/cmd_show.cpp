// skl show SKILL[@REV]: one version of a skill: source, version number, dependencies.
#include <unistd.h>

#include "cli/commands.h"
#include "cli/common.h"
#include "engine/skills.h"
#include "repo_format/json_io.h"

namespace skl::cli {
namespace {

struct ShowOptions {
  std::string target;
  bool json = false, source_only = false;
};

int run_show(const ShowOptions& o) {
  auto ref = engine::parse_skill_ref(o.target);
  if (!ref) return report(ref.error());
  auto repo = open_repo();
  if (!repo) return report(repo.error());
  auto v = engine::resolve_skill(*repo, *ref);
  if (!v) return report(v.error());
  print_warnings(*repo);
  if (o.source_only) {
    // The source exactly when it goes to a file or a pipe (skl show NAME --source > NAME.py); on a
    // terminal its control characters are shown, as everywhere else.
    if (::isatty(STDOUT_FILENO)) out(v->source);
    else out_data(v->source);
    return 0;
  }
  if (o.json) {
    format::Json j = {{"id", v->id},           {"name", v->name},         {"status", v->status},
                      {"description", v->description}, {"created", v->created}, {"source", v->source},
                      {"commit", v->commit},   {"version", v->version},   {"versions", v->version_count},
                      {"version_commit", v->version_commit}, {"event", v->event}, {"calls", v->calls},
                      {"called_by", v->callers}};
    out_json(j);
    return 0;
  }
  bool c = globals().color_out;
  std::string text = colored("skill " + v->name, "\033[1m", c) + " (" + v->id + ")  " + v->status + "\n";
  text += "commit   " + v->commit + "\n";
  if (v->version)
    text += "version  " + std::to_string(v->version) + " of " + std::to_string(v->version_count) + " (made by " +
            v->event + " " + short_oid(v->version_commit) + ", " + format_time(v->time, 0) + ")\n";
  else
    text += "version  none yet (" + std::string(v->status == "proposed" ? "proposed, not implemented" : "no version") + ")\n";
  auto list = [](const std::vector<std::string>& v) {
    std::string s;
    for (const auto& x : v) s += (s.empty() ? "" : ", ") + x;
    return s.empty() ? std::string("-") : s;
  };
  text += "calls    " + list(v->calls) + "\n";
  text += "used by  " + list(v->callers) + "\n\n";
  text += v->source;
  out(text);
  return 0;
}

}  // namespace

void setup_show(CLI::App& app) {
  auto o = std::make_shared<ShowOptions>();
  auto* cmd = add_command(app, "show", "Show a skill at a revision: source, version, dependencies", o, run_show);
  cmd->add_option("SKILL[@REV]", o->target,
                  "Skill, optionally at a commit, a branch or a version number (@3 = third version)")->required();
  cmd->add_flag("--source", o->source_only, "Print only the source");
  cmd->add_flag("--json", o->json, "Print the skill version as JSON");
}

}  // namespace skl::cli
