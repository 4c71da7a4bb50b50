// skl diff SKILL@A [SKILL@B]: unified diff of two versions of a skill's source, or with
// --behaviour how the tasks fare under each.
#include <cmath>
#include <map>

#include "cli/commands.h"
#include "cli/common.h"
#include "engine/history.h"
#include "engine/testing.h"
#include "repo_format/json_io.h"

namespace skl::cli {
namespace {

struct DiffOptions {
  std::string a, b;
  bool stat = false, json = false, behaviour = false, only_changed = false;
  int jobs = 0;
};

std::string label(const engine::SkillVersion& v) {
  return v.name + "@" + (v.version ? std::to_string(v.version) : short_oid(v.commit, 7));
}

// skl diff --behaviour SKILL@A SKILL@B: the tasks in scope (SKILL's and its callers') run with
// SKILL at A and at B, everything else as on the branch.
int run_behaviour(engine::Repo& repo, const engine::SkillDiff& d, const DiffOptions& o) {
  if (!o.json) note("running the tasks with " + label(d.from) + ", then with " + label(d.to) + "…");
  engine::TestOptions t;
  t.jobs = o.jobs;
  auto all = engine::behaviour_diff(repo, d.to.name, d.from.source, d.to.source, t);
  if (!all) return report(all.error());
  std::vector<engine::BehaviourRow> rows;
  for (const auto& r : *all)
    if (!o.only_changed || r.changed) rows.push_back(r);
  if (o.json) {
    format::Json tasks = format::Json::array();
    for (const auto& row : rows)
      tasks.push_back({{"task", row.task}, {"skill", row.skill}, {"instruction", row.instruction},
                       {"a", {{"result", std::string(engine::to_string(row.a))}, {"reason", row.reason_a}, {"max_error_mm", row.error_a_mm}}},
                       {"b", {{"result", std::string(engine::to_string(row.b))}, {"reason", row.reason_b}, {"max_error_mm", row.error_b_mm}}}});
    out_json({{"from", {{"name", d.from.name}, {"commit", d.from.commit}, {"version", d.from.version}}},
              {"to", {{"name", d.to.name}, {"commit", d.to.commit}, {"version", d.to.version}}},
              {"tasks", tasks}});
    return 0;
  }
  std::string la = label(d.from), lb = label(d.to);
  char buf[512];
  std::string text;
  std::snprintf(buf, sizeof buf, "%-20s %-16s %-7s %-7s %10s %10s  %s\n", "task", "skill", "A", "B", "err A mm", "err B mm",
                "instruction");
  if (!rows.empty()) text += buf;
  for (const auto& row : rows) {
    std::snprintf(buf, sizeof buf, "%-20s %-16s %-7s %-7s %10.1f %10.1f  %s\n", row.task.c_str(), row.skill.c_str(),
                  std::string(engine::to_string(row.a)).c_str(), std::string(engine::to_string(row.b)).c_str(), row.error_a_mm,
                  row.error_b_mm, row.instruction.substr(0, row.instruction.find('\n')).c_str());
    text += buf;
  }
  note("A = " + la + ", B = " + lb + "; errors are the largest object x-y error against the recorded final scene");
  if (rows.empty()) note(o.only_changed ? "no task behaves differently" : "no tasks in scope");
  out(text);
  return 0;
}

int run_diff(const DiffOptions& o) {
  auto a = engine::parse_skill_ref(o.a);
  if (!a) return report(a.error());
  engine::SkillRef b_ref{a->name, ""};
  bool previous = false;
  if (!o.b.empty()) {
    auto b = engine::parse_skill_ref(o.b);
    if (!b) return report(b.error());
    b_ref = *b;
  } else if (a->rev.empty()) {
    previous = true;  // skl diff SKILL: the previous version against the current one
  }
  auto repo = open_repo();
  if (!repo) return report(repo.error());
  auto d = engine::diff_skill(*repo, *a, b_ref, previous);
  if (!d) return report(d.error());
  print_warnings(*repo);
  if (o.behaviour) return run_behaviour(*repo, *d, o);
  if (o.only_changed) return report(Error::invalid("--only-changed needs --behaviour"));
  if (o.json) {
    format::Json hunks = format::Json::array();
    for (const auto& h : d->hunks) {
      format::Json lines = format::Json::array();
      for (const auto& l : h.lines) lines.push_back({{"origin", std::string(1, l.origin)}, {"content", l.content}});
      hunks.push_back({{"header", h.header}, {"lines", lines}});
    }
    auto side = [](const engine::SkillVersion& v) {
      return format::Json{{"name", v.name}, {"id", v.id}, {"commit", v.commit}, {"version", v.version}};
    };
    out_json({{"from", side(d->from)}, {"to", side(d->to)}, {"added", d->added}, {"removed", d->removed},
              {"hunks", hunks}, {"patch", d->patch}});
    return 0;
  }
  if (o.stat) {
    std::string path = d->from.name == d->to.name ? "skills/" + d->to.name + ".py"
                                                  : "skills/{" + d->from.name + " => " + d->to.name + "}.py";
    size_t n = d->added + d->removed;
    std::string bar = std::string(std::min<size_t>(d->added, 50), '+') + std::string(std::min<size_t>(d->removed, 50), '-');
    out(" " + path + " | " + std::to_string(n) + (n ? " " + bar : "") + "\n 1 file changed, " + std::to_string(d->added) +
        " insertion" + (d->added == 1 ? "" : "s") + "(+), " + std::to_string(d->removed) + " deletion" +
        (d->removed == 1 ? "" : "s") + "(-)\n");
    return 0;
  }
  if (d->patch.empty()) {
    note(label(d->from) + " and " + label(d->to) + " have the same source");
    return 0;
  }
  bool c = globals().color_out;
  std::string text;
  size_t start = 0;
  while (start < d->patch.size()) {
    size_t nl = d->patch.find('\n', start);
    std::string line = d->patch.substr(start, nl == std::string::npos ? std::string::npos : nl - start);
    const char* col = nullptr;
    if (line.rfind("+++", 0) == 0 || line.rfind("---", 0) == 0 || line.rfind("diff ", 0) == 0) col = "\033[1m";
    else if (line.rfind("@@", 0) == 0) col = "\033[36m";
    else if (!line.empty() && line[0] == '+') col = "\033[32m";
    else if (!line.empty() && line[0] == '-') col = "\033[31m";
    text += (col ? colored(line, col, c) : line) + "\n";
    start = nl == std::string::npos ? d->patch.size() : nl + 1;
  }
  out(text);
  return 0;
}

}  // namespace

void setup_diff(CLI::App& app) {
  auto o = std::make_shared<DiffOptions>();
  auto* cmd = add_command(app, "diff", "Show how a skill's source changed between two versions", o, run_diff);
  cmd->add_option("SKILL@A", o->a, "From (SKILL alone: the previous version; SKILL@A alone: A against the current)")->required();
  cmd->add_option("SKILL@B", o->b, "To (default: the current version on the branch)");
  cmd->add_flag("--stat", o->stat, "Only the number of changed lines");
  cmd->add_flag("--json", o->json, "Print the diff as JSON (hunks and lines; with --behaviour, the table)");
  auto* beh = cmd->add_flag("--behaviour,--behavior", o->behaviour,
                            "Run the tasks of SKILL and of its callers with each version and compare the results");
  cmd->add_flag("--only-changed", o->only_changed, "With --behaviour, only the tasks whose result or error changed");
  cmd->add_option("-j,--jobs", o->jobs, "With --behaviour, rollouts at once (default: the number of cores)")
      ->type_name("N")
      ->check(CLI::Range(1, 256));
  beh->excludes(cmd->get_option("--stat"));
}

}  // namespace skl::cli
