#include "engine/status.h"

#include "engine/repo_impl.h"

namespace skl::engine {

Result<StatusReport> status(Repo& repo) {
  RepoImpl& r = repo.impl();
  StatusReport s;
  if (auto b = r.head_branch_ref()) s.branch = b->substr(11);
  auto head = r.head_commit();
  if (head) {
    s.head = git::hex(*head);
    git::Commit c = git::lookup_commit(r.raw(), *head);
    s.head_subject = git_commit_summary(c.get());
    git::Tree t = git::commit_tree(c.get());
    s.problems = r.read_skills(t.get()).problems;
  }
  if (!s.branch.empty()) {
    SKL_TRY(auto skills, list_skills(repo));
    s.skills = std::move(skills);
  }
  s.merge = merge_state(repo);

  git_status_options opts = GIT_STATUS_OPTIONS_INIT;
  opts.show = GIT_STATUS_SHOW_WORKDIR_ONLY;
  opts.flags = GIT_STATUS_OPT_INCLUDE_UNTRACKED | GIT_STATUS_OPT_RECURSE_UNTRACKED_DIRS;
  git_status_list* raw = nullptr;
  if (git_status_list_new(&raw, r.raw(), &opts) == 0) {
    std::unique_ptr<git_status_list, void (*)(git_status_list*)> list(raw, git_status_list_free);
    for (size_t i = 0; i < git_status_list_entrycount(list.get()); ++i) {
      const git_status_entry* e = git_status_byindex(list.get(), i);
      const git_diff_delta* d = e->index_to_workdir;
      if (!d) continue;
      std::string path = d->new_file.path ? d->new_file.path : d->old_file.path;
      bool ours = path == format::k_config_path || path.rfind("skills/", 0) == 0 || path.rfind("tasks/", 0) == 0 ||
                  path.rfind("scenes/", 0) == 0;
      if (!ours) continue;
      std::string kind = (e->status & GIT_STATUS_WT_NEW) ? "new" : (e->status & GIT_STATUS_WT_DELETED) ? "deleted" : "modified";
      s.local_changes.push_back({path, kind});
    }
  }
  return s;
}

}  // namespace skl::engine
