// skl status: branch, skills, merge in progress, local changes.
#include "cli/commands.h"
#include "cli/common.h"
#include "cli/teaching.h"
#include "engine/status.h"
#include "repo_format/json_io.h"

namespace skl::cli {
namespace {

struct StatusOptions {
  bool json = false;
};

int run_status(const StatusOptions& o) {
  auto repo = open_repo();
  if (!repo) return report(repo.error());
  auto st = engine::status(*repo);
  if (!st) return report(st.error());
  print_warnings(*repo);
  const auto& s = *st;
  if (o.json) {
    format::Json j;
    j["branch"] = s.branch.empty() ? format::Json(nullptr) : format::Json(s.branch);
    j["head"] = s.head;
    format::Json skills = format::Json::array();
    for (const auto& k : s.skills)
      skills.push_back({{"id", k.id}, {"name", k.name}, {"status", k.status}, {"description", k.description},
                        {"versions", k.versions}, {"calls", k.calls}});
    j["skills"] = skills;
    format::Json conflicts = format::Json::array();
    for (const auto& c : s.merge.conflicts) conflicts.push_back({{"name", c.skill}, {"reason", c.reason}, {"resolved", c.resolved}});
    j["merge"] = s.merge.in_progress ? format::Json{{"theirs", s.merge.theirs}, {"label", s.merge.theirs_label}, {"conflicts", conflicts}}
                                     : format::Json(nullptr);
    format::Json local = format::Json::array();
    for (const auto& l : s.local_changes) local.push_back({{"path", l.path}, {"kind", l.kind}});
    j["local_changes"] = local;
    j["problems"] = s.problems;
    out_json(j);
    return 0;
  }
  std::string text;
  text += s.branch.empty() ? "HEAD detached at " + short_oid(s.head) + "\n" : "On branch " + s.branch + "\n";
  text += "Last event: " + short_oid(s.head) + " " + s.head_subject + "\n";
  if (s.skills.empty()) {
    text += "\nNo skills yet (propose one with 'skl propose NAME --header FILE').\n";
  } else {
    size_t w = 4;
    for (const auto& k : s.skills) w = std::max(w, k.name.size());
    text += "\nSkills (" + std::to_string(s.skills.size()) + "):\n";
    for (const auto& k : s.skills) {
      std::string name = k.name + std::string(w - k.name.size(), ' ');
      std::string ver = k.versions ? "v" + std::to_string(k.versions) : "-";
      char line[64];
      std::snprintf(line, sizeof line, "  %s  %-11s %-4s ", name.c_str(), k.status.c_str(), ver.c_str());
      text += line + k.description + "\n";
    }
  }
  if (s.merge.in_progress) {
    text += "\nMerging " + s.merge.theirs_label + " (" + short_oid(s.merge.theirs) + "):\n";
    for (const auto& c : s.merge.conflicts)
      text += std::string("  ") + (c.resolved ? "resolved:  " : "conflict:  ") + c.skill + " (" + c.reason + ")\n";
    text += "  (resolve with 'skl edit NAME', then 'skl merge --continue'; or 'skl merge --abort')\n";
  }
  if (!s.local_changes.empty()) {
    text += "\nChanged by hand in the working tree (not recorded):\n";
    for (const auto& l : s.local_changes) text += "  " + l.kind + ": " + l.path + "\n";
    text += "  (record a skill with 'skl edit NAME --file skills/NAME.py')\n";
  }
  for (const auto& p : s.problems) text += "\nproblem: " + p + "\n";
  text += session_status_text(*repo);
  out(text);
  return 0;
}

}  // namespace

void setup_status(CLI::App& app) {
  auto o = std::make_shared<StatusOptions>();
  auto* cmd = add_command(app, "status", "Show the branch, the skills and anything in progress", o, run_status);
  cmd->add_flag("--json", o->json, "Print the status as JSON");
}

}  // namespace skl::cli
