#include "engine/tasks.h"

#include <algorithm>

#include "engine/merge.h"
#include "engine/repo_impl.h"

namespace skl::engine {
namespace {


std::vector<TaskEntry> read_tasks(RepoImpl& r, const git_tree* tree, std::vector<std::string>* problems) {
  std::vector<TaskEntry> out;
  TreeSkills skills = r.read_skills(tree);
  auto dir = git::subtree_id(tree, "tasks");
  if (!dir) return out;
  git::Tree tt = git::lookup_tree(r.raw(), *dir);
  for (size_t i = 0; i < git_tree_entrycount(tt.get()); ++i) {
    const git_tree_entry* e = git_tree_entry_byindex(tt.get(), i);
    std::string path = std::string("tasks/") + git_tree_entry_name(e);
    if (git_tree_entry_type(e) != GIT_OBJECT_BLOB || !path.ends_with(".json")) continue;
    auto j = format::parse_json(git::read_blob(r.raw(), *git_tree_entry_id(e)), path);
    if (!j) {
      if (problems) problems->push_back(j.error().message);
      continue;
    }
    auto task = format::task_from_json(*j, path);
    if (!task) {
      if (problems) problems->push_back(task.error().message);
      continue;
    }
    TaskEntry te;
    te.task = std::move(*task);
    if (const SkillFile* f = skills.by_id(te.task.skill_id)) te.skill_name = f->meta.name;
    te.blob = git::hex(*git_tree_entry_id(e));
    out.push_back(std::move(te));
  }
  std::sort(out.begin(), out.end(), [](const TaskEntry& a, const TaskEntry& b) { return a.task.id < b.task.id; });
  return out;
}

}  // namespace

Result<std::string> resolve_commit(Repo& repo, const std::string& rev) {
  RepoImpl& r = repo.impl();
  if (rev.empty() || rev == "HEAD") {
    auto head = r.head_commit();
    if (!head) return Error::not_found("the branch has no commit yet");
    return git::hex(*head);
  }
  git_object* obj = nullptr;
  if (git_revparse_single(&obj, r.raw(), rev.c_str()) < 0)
    return Error::not_found("unknown revision '" + rev + "'", "use a commit, a branch, or HEAD~N");
  git::Object o(obj);
  git_object* peeled = nullptr;
  if (git_object_peel(&peeled, o.get(), GIT_OBJECT_COMMIT) < 0) return Error::invalid("revision '" + rev + "' is not a commit");
  std::string hex = git::hex(*git_object_id(peeled));
  git_object_free(peeled);
  return hex;
}

Result<std::vector<TaskEntry>> list_tasks(Repo& repo, const std::string& rev, std::vector<std::string>* problems) {
  RepoImpl& r = repo.impl();
  if (rev.empty() && !r.head_commit()) return std::vector<TaskEntry>{};
  SKL_TRY(std::string hex, resolve_commit(repo, rev));
  git::Commit c = git::lookup_commit(r.raw(), *git::parse_oid(hex));
  git::Tree t = git::commit_tree(c.get());
  return read_tasks(r, t.get(), problems);
}

Result<TaskEntry> find_task(Repo& repo, std::string_view id_or_prefix, const std::string& rev) {
  std::string want(id_or_prefix);
  if (want.empty()) return Error::invalid("empty task id");
  if (!want.starts_with("tk-")) want = "tk-" + want;
  SKL_TRY(auto tasks, list_tasks(repo, rev));
  std::vector<const TaskEntry*> hits;
  for (const auto& t : tasks) {
    if (t.task.id == want) return t;
    if (t.task.id.starts_with(want)) hits.push_back(&t);
  }
  if (hits.size() == 1) return *hits[0];
  if (hits.empty())
    return Error::not_found("no task '" + std::string(id_or_prefix) + "'" + (rev.empty() ? "" : " at " + rev),
                            "run 'skl task list' to see the tasks");
  std::string names;
  for (size_t i = 0; i < hits.size() && i < 5; ++i) names += (i ? ", " : "") + hits[i]->task.id;
  return Error::invalid("task id '" + std::string(id_or_prefix) + "' is ambiguous: " + names, "give more digits");
}

Result<CommitResult> add_task(Repo& repo, NewTask t, std::string* task_id_out) {
  SKL_TRY_STATUS(format::check_skill_name(t.skill));
  if (merge_state(repo).in_progress)
    return Error::conflict("a merge is in progress", "finish it with 'skl merge --continue' or 'skl merge --abort' first");
  if (t.task.instruction.find_first_not_of(" \t\n") == std::string::npos)
    return Error::invalid("a task needs an instruction", "give one with --instruction TEXT");
  if (t.task.id.empty()) t.task.id = format::new_task_id();
  if (!format::is_task_id(t.task.id)) return Error::invalid("'" + t.task.id + "' is not a task id");
  if (t.task.created.empty()) t.task.created = now_rfc3339();
  RepoImpl& r = repo.impl();
  CommitResult out;
  SKL_TRY_STATUS(r.write_op("task-add", "task add " + t.skill, [&](Writer& w) -> Status {
    if (!t.expected_tip.empty() && (!w.tip() || git::hex(*w.tip()) != t.expected_tip))
      return Error::conflict("the branch moved while the task was rolled out (now at " +
                                 (w.tip() ? git::hex(*w.tip()).substr(0, 10) : std::string("nothing")) + ")",
                             "run the command again: the task must be recorded with the skills it ran with");
    git::Tree tip = w.tip_tree();
    TreeSkills skills = r.read_skills(tip.get());
    const SkillFile* f = skills.by_name(t.skill);
    if (!f) return Error::not_found("no skill named '" + t.skill + "'", "run 'skl status' to list the skills");
    if (git::blob_id_at(tip.get(), format::task_path(t.task.id)))
      return Error::invalid("a task with id " + t.task.id + " already exists");
    t.task.skill_id = f->meta.id;
    format::SkillMeta meta = f->meta;
    std::vector<FileEdit> edits{{format::task_path(t.task.id), format::canonical(format::to_json(t.task))}};
    if (meta.status != format::SkillStatus::accepted) {
      meta.status = format::SkillStatus::accepted;
      edits.push_back({format::skill_meta_path(meta.name), format::canonical(format::to_json(meta))});
    }
    format::CommitMessage msg;
    msg.subject = t.event + " " + meta.name + ": " + first_line(t.task.instruction);
    msg.body = t.message;
    msg.add(format::k_trailer_event, t.event);
    msg.add(format::k_trailer_skill, meta.name);
    msg.add(format::k_trailer_skill_id, meta.id);
    msg.add(format::k_trailer_task, t.task.id);
    msg.add(format::k_trailer_result, "pass");
    SKL_TRY(git_oid id, w.commit(edits, msg));
    out = {git::hex(id), msg.subject};
    return ok();
  }));
  if (task_id_out) *task_id_out = t.task.id;
  return out;
}

Result<CommitResult> remove_task(Repo& repo, std::string_view id_or_prefix, const std::string& message) {
  if (merge_state(repo).in_progress)
    return Error::conflict("a merge is in progress", "finish it with 'skl merge --continue' or 'skl merge --abort' first");
  SKL_TRY(TaskEntry te, find_task(repo, id_or_prefix));
  RepoImpl& r = repo.impl();
  CommitResult out;
  SKL_TRY_STATUS(r.write_op("task-rm", "task rm " + te.task.id, [&](Writer& w) -> Status {
    git::Tree tip = w.tip_tree();
    if (!git::blob_id_at(tip.get(), format::task_path(te.task.id)))
      return Error::conflict("task " + te.task.id + " was removed by another operation");
    format::CommitMessage msg;
    msg.subject = "rm task " + te.task.id + (te.skill_name.empty() ? "" : " of " + te.skill_name) + ": " +
                  first_line(message.empty() ? te.task.instruction : message);
    msg.body = message;
    msg.add(format::k_trailer_event, "rm");
    if (!te.skill_name.empty()) msg.add(format::k_trailer_skill, te.skill_name);
    msg.add(format::k_trailer_skill_id, te.task.skill_id);
    msg.add(format::k_trailer_task, te.task.id);
    SKL_TRY(git_oid id, w.commit({{format::task_path(te.task.id), std::nullopt}}, msg));
    out = {git::hex(id), msg.subject};
    return ok();
  }));
  return out;
}

}  // namespace skl::engine
