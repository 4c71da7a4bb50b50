// skl bisect TASK: the first commit at which a task stops passing (SPEC §3, §9).
#include "cli/commands.h"
#include "cli/common.h"
#include "engine/testing.h"
#include "repo_format/json_io.h"

namespace skl::cli {
namespace {

struct BisectOptions {
  std::string task, good, bad;
  bool json = false;
};

int run_bisect(const BisectOptions& o) {
  auto repo = open_repo();
  if (!repo) return report(repo.error());
  auto res = engine::bisect(*repo, o.task, o.good, o.bad, [&](const engine::BisectProbe& p) {
    if (!o.json)
      note("probed " + short_oid(p.commit, 7) + " " + std::string(engine::to_string(p.outcome)) + (p.cached ? " (cached)" : "") +
           "  " + p.subject);
  });
  if (!res) return report(res.error());
  print_warnings(*repo);
  if (o.json) {
    format::Json probes = format::Json::array();
    for (const auto& p : res->probes)
      probes.push_back({{"commit", p.commit}, {"subject", p.subject}, {"result", std::string(engine::to_string(p.outcome))},
                        {"reason", p.reason}, {"cached", p.cached}});
    out_json(format::Json{{"task", res->task_id}, {"instruction", res->instruction}, {"good", res->good},
                          {"bad", res->bad}, {"candidates", res->candidates}, {"first_bad", res->first_bad},
                          {"subject", res->subject}, {"event", res->event}, {"body", res->body},
                          {"probes", probes}});
    return 0;
  }
  std::string text = res->first_bad + " is the first commit where task " + res->task_id + " fails\n";
  text += "  " + res->subject + "\n";
  text += "  event: " + (res->event.empty() ? std::string("(none: a plain git commit)") : res->event) + "\n";
  if (!res->body.empty()) {
    text += "  text:\n";
    for (size_t start = 0; start < res->body.size();) {
      size_t nl = res->body.find('\n', start);
      text += "    " + res->body.substr(start, nl == std::string::npos ? std::string::npos : nl - start) + "\n";
      if (nl == std::string::npos) break;
      start = nl + 1;
    }
  }
  for (const auto& p : res->probes)
    if (p.commit == res->first_bad) text += "  there: " + p.reason + "\n";
  note(std::to_string(res->probes.size()) + " probes over " + std::to_string(res->candidates) + " commits");
  out(text);
  return 0;
}

}  // namespace

void setup_bisect(CLI::App& app) {
  auto o = std::make_shared<BisectOptions>();
  auto* cmd = add_command(app, "bisect", "Find the first commit at which a task stops passing", o, run_bisect);
  cmd->add_option("TASK", o->task, "Task id or unique prefix")->required();
  cmd->add_option("--good", o->good, "A commit where the task passes (default: the commit that added it)")->type_name("REV");
  cmd->add_option("--bad", o->bad, "A commit where it fails (default: HEAD)")->type_name("REV");
  cmd->add_flag("--json", o->json, "Print the answer and every probe as JSON");
  cmd->footer(
      "Walks the current branch's first-parent history between GOOD and BAD by halves, re-running\n"
      "the task as recorded at BAD with the skills of each probed commit (results are cached).\n"
      "Exit status: 0 found, 1 nothing to bisect (the task passes at BAD or fails at GOOD), 2 bad usage.\n"
      "Example:\n"
      "  skl bisect tk-3f2a --good main~20");
}

}  // namespace skl::cli
