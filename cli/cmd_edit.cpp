// skl edit NAME [--file FILE]: a new revision of a skill by hand ($EDITOR when no file). During a
// merge, editing a conflicting skill records its resolution.
#include <filesystem>

#include "cli/commands.h"
#include "cli/common.h"
#include "cli/teaching.h"
#include "engine/merge.h"
#include "engine/skills.h"

namespace skl::cli {
namespace {

struct EditOptions {
  std::string name, file, message, task_file;
  bool json = false;
};

CLI::Option* g_name_option = nullptr;  // given, even empty: a skill edit; absent: the session's

int run_edit(const EditOptions& o) {
  if (g_name_option && g_name_option->count() == 0) return run_session_edit(o.file, o.task_file, o.message, o.json);
  if (!o.task_file.empty()) return report(Error::invalid("--task-file is for a teaching session's attempt ('skl edit' without NAME)"));
  auto repo = open_repo();
  if (!repo) return report(repo.error());
  if (auto st = format::check_skill_name(o.name); !st) return report(st.error());
  bool merging = engine::merge_state(*repo).in_progress;
  // The version this edit starts from: if another operation changes the skill before we commit,
  // the edit is refused instead of silently overwriting it.
  std::optional<std::string> expected;
  std::string initial;
  if (merging && o.file.empty()) {
    auto t = engine::conflict_text(*repo, o.name);
    if (!t) return report(t.error());
    initial = *t;
  } else if (!merging) {
    auto cur = engine::resolve_skill(*repo, {o.name, ""});
    if (!cur) return report(cur.error());
    expected = cur->source;
    initial = cur->source;
  }
  std::string source;
  std::string kept;
  if (!o.file.empty()) {
    auto t = read_input_file(o.file);
    if (!t) return report(t.error());
    source = *t;
  } else {
    std::string dir = repo->git_dir() + "skl/edit/" + o.name + "/";
    auto t = edit_in_editor(initial, ".py", dir);
    if (!t) return report(t.error());
    source = t->text;
    kept = t->path;
    if (source == initial) {
      std::filesystem::remove(kept);
      note("nothing changed; no new revision of '" + o.name + "'");
      return 0;
    }
  }
  auto r = engine::edit_skill(*repo, o.name, source, o.message, expected);
  if (!r) {
    Error e = r.error();
    if (!kept.empty()) e.hint += (e.hint.empty() ? "" : "; ") + std::string("your text is kept in ") + kept;
    return report(e);
  }
  print_warnings(*repo);
  if (!kept.empty()) std::filesystem::remove(kept);
  if (merging) {
    out("resolved " + o.name + "\n");
    note("when every conflict is resolved, run 'skl merge --continue'");
    return 0;
  }
  if (o.json) out_json(format::Json{{"commit", r->commit}, {"subject", r->subject}});
  else out("[" + short_oid(r->commit, 7) + "] " + r->subject + "\n");
  return 0;
}

}  // namespace

void setup_edit(CLI::App& app) {
  auto o = std::make_shared<EditOptions>();
  auto* cmd = add_command(app, "edit", "Write a new revision of a skill by hand", o, run_edit);
  g_name_option = cmd->add_option("NAME", o->name, "Skill to edit (none: the open teaching session's current attempt)");
  cmd->add_option("--task-file", o->task_file, "With no NAME: the attempt's task code from FILE")->type_name("FILE");
  cmd->add_option("--file", o->file, "Take the new source from FILE ('-' = stdin) instead of $EDITOR")->type_name("FILE");
  cmd->add_option("-m,--message", o->message, "What changed and why (the commit body)")->type_name("TEXT")->check(utf8_text());
  cmd->add_flag("--json", o->json, "Print the new commit as JSON");
}

}  // namespace skl::cli
