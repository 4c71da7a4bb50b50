// skl diff SKILL@A [SKILL@B]: unified diff of two versions of a skill's source.
#include "cli/commands.h"
#include "cli/common.h"
#include "engine/history.h"
#include "repo_format/json_io.h"

namespace skl::cli {
namespace {

struct DiffOptions {
  std::string a, b;
  bool stat = false, json = false;
};

std::string label(const engine::SkillVersion& v) {
  return v.name + "@" + (v.version ? std::to_string(v.version) : short_oid(v.commit, 7));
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
    out(format::canonical({{"from", side(d->from)}, {"to", side(d->to)}, {"added", d->added}, {"removed", d->removed},
                           {"hunks", hunks}, {"patch", d->patch}}));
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
  cmd->add_flag("--json", o->json, "Print the diff as JSON (hunks and lines)");
}

}  // namespace skl::cli
