// skl log [SKILL]: the event history of the branch or of one skill, read from the index.
#include <bit>

#include "cli/commands.h"
#include "cli/common.h"
#include "engine/graph.h"
#include "engine/history.h"
#include "repo_format/records.h"
#include "repo_format/json_io.h"

namespace skl::cli {
namespace {

struct LogOptions {
  std::string skill, event, branch;
  bool oneline = false, graph = false, json = false;
  bool skill_given = false;  // `skl log ""` names a skill (an invalid one), it is not `skl log`
  size_t limit = 0;
};

// As git: long enough to be unique among this many objects (about 4 per event), at least 7.
size_t abbrev_length(int64_t commits) {
  auto objects = static_cast<uint64_t>(std::max<int64_t>(commits, 1)) * 4;
  size_t bits = static_cast<size_t>(std::bit_width(objects));
  return std::max<size_t>(7, (bits + 1) / 2);
}

int run_log(const LogOptions& o) {
  auto repo = open_repo();
  if (!repo) return report(repo.error());
  if (o.skill_given)
    if (auto st = format::check_skill_name(o.skill); !st) return report(st.error());
  engine::LogRequest req{o.skill, o.event, o.branch, o.limit, !o.oneline || o.json};
  auto res = engine::log(*repo, req);
  if (!res) return report(res.error());
  print_warnings(*repo);
  const auto& rows = res->rows;
  if (o.json) {
    format::Json arr = format::Json::array();
    for (const auto& r : rows)
      arr.push_back({{"commit", r.oid},      {"parents", r.parents}, {"author", r.author}, {"email", r.email},
                     {"time", r.time},       {"subject", r.subject}, {"body", r.body},     {"event", r.event},
                     {"skills", r.skills},   {"trailers", r.trailers}});
    out_json(arr);
    return 0;
  }
  bool c = globals().color_out;
  size_t abbrev = abbrev_length(res->commit_count);
  std::string branch = res->branch_ref.substr(11);
  engine::GraphDrawer graph;
  std::vector<std::string> before, after;
  std::string text;
  text.reserve(rows.size() * 64);
  for (const auto& r : rows) {
    std::string prefix = o.graph ? graph.next({r.oid, r.parents}, before, after) : "";
    for (const auto& b : before) text += b + "\n";
    std::string pad = o.graph ? graph.padding() : "";
    std::string decoration = r.oid == res->head ? " (" + colored("HEAD -> " + branch, "\033[36m", c) + ")" : "";
    if (o.oneline) {
      text += prefix;
      if (c) text += colored(r.oid.substr(0, abbrev), "\033[33m", c);
      else text.append(r.oid, 0, abbrev);
      text += decoration;
      text += ' ';
      text += r.subject;
      text += '\n';
    } else {
      text += prefix + colored("commit " + r.oid, "\033[33m", c) + decoration + "\n";
      if (r.parents.size() > 1) {
        text += pad + "Merge:";
        for (const auto& p : r.parents) text += " " + p.substr(0, abbrev);
        text += "\n";
      }
      text += pad + "Author: " + r.author + " <" + r.email + ">\n";
      text += pad + "Date:   " + format_time(r.time, r.tz_offset_min) + "\n";
      text += pad + "\n" + pad + "    " + r.subject + "\n";
      if (!r.body.empty()) {
        text += pad + "\n";
        size_t start = 0;
        while (start <= r.body.size()) {
          size_t nl = r.body.find('\n', start);
          std::string line = r.body.substr(start, nl == std::string::npos ? std::string::npos : nl - start);
          text += pad + (line.empty() ? "" : "    " + line) + "\n";
          if (nl == std::string::npos) break;
          start = nl + 1;
        }
      }
      if (!r.trailers.empty()) {
        text += pad + "\n";
        size_t start = 0;
        while (start < r.trailers.size()) {
          size_t nl = r.trailers.find('\n', start);
          text += pad + "    " + r.trailers.substr(start, nl - start) + "\n";
          start = nl == std::string::npos ? r.trailers.size() : nl + 1;
        }
      }
      text += pad + "\n";
    }
    for (const auto& a : after) text += a + "\n";
    if (text.size() > (1 << 16)) {
      out(text);
      text.clear();
    }
  }
  out(text);
  return 0;
}

}  // namespace

void setup_log(CLI::App& app) {
  auto o = std::make_shared<LogOptions>();
  auto* cmd = add_command(app, "log", "Show the event history of the branch or of one skill", o, run_log);
  cmd->add_option("SKILL", o->skill, "Only events that changed this skill (followed across renames)")
      ->each([o](const std::string&) { o->skill_given = true; });
  cmd->add_option("--event", o->event, "Only events of this kind (propose, edit, accept, revert, merge, mv, rm …)")->type_name("KIND");
  cmd->add_option("--branch", o->branch, "Show this branch instead of the current one")->type_name("NAME");
  cmd->add_flag("--oneline", o->oneline, "One line per event: abbreviated commit and subject");
  cmd->add_flag("--graph", o->graph, "Draw the commit graph beside the log");
  cmd->add_option("-n,--max-count", o->limit, "Show at most N events")->type_name("N");
  cmd->add_flag("--json", o->json, "Print the events as a JSON array");
}

}  // namespace skl::cli
