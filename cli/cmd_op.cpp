// skl op log: every operation that moved a ref, newest first.
#include "cli/commands.h"
#include "cli/common.h"
#include "engine/oplog.h"
#include "repo_format/json_io.h"

namespace skl::cli {
namespace {

struct OpOptions {
  size_t limit = 0;
  bool json = false;
};

int run_op_log(const OpOptions& o) {
  auto repo = open_repo();
  if (!repo) return report(repo.error());
  auto ops = engine::op_log(*repo, o.limit);
  if (!ops) return report(ops.error());
  if (o.json) {
    format::Json arr = format::Json::array();
    for (const auto& op : *ops) {
      format::Json changes = format::Json::array();
      for (const auto& c : op.changes) changes.push_back({{"ref", c.ref}, {"before", c.before}, {"after", c.after}});
      arr.push_back({{"id", op.id}, {"kind", op.kind}, {"description", op.description}, {"command", op.command},
                     {"user", op.user}, {"time", op.time}, {"target", op.target}, {"changes", changes},
                     {"head_before", op.head_before}, {"head_after", op.head_after}});
    }
    out_json(arr);
    return 0;
  }
  std::string text;
  bool c = globals().color_out;
  for (const auto& op : *ops) {
    text += colored(short_oid(op.id, 12), "\033[34m", c) + " " + format_time(op.time, 0) + " " + op.user + "\n";
    text += "    " + op.description + "\n";
    if (!op.command.empty()) text += "    args: " + op.command + "\n";
    for (const auto& ch : op.changes)
      text += "    " + ch.ref + ": " + (ch.before.empty() ? "(none)" : short_oid(ch.before, 7)) + " -> " +
              (ch.after.empty() ? "(deleted)" : short_oid(ch.after, 7)) + "\n";
    if (op.head_before != op.head_after && !op.head_before.empty())
      text += "    HEAD: " + op.head_before + " -> " + op.head_after + "\n";
  }
  out(text);
  return 0;
}

}  // namespace

void setup_op(CLI::App& app) {
  auto* op = app.add_subcommand("op", "The operation log (what undo and redo act on)");
  op->require_subcommand(1);
  auto o = std::make_shared<OpOptions>();
  auto* cmd = add_command(*op, "log", "List the operations that moved refs, newest first", o, run_op_log);
  cmd->add_option("-n,--limit", o->limit, "Show at most N operations")->type_name("N");
  cmd->add_flag("--json", o->json, "Print the operations as JSON");
}

}  // namespace skl::cli
