#include "engine/history.h"

#include "engine/index.h"
#include "engine/repo_impl.h"
#include "repo_format/message.h"

namespace skl::engine {

namespace {
Result<LogResult> log_once(Repo& repo, const LogRequest& req);
}

Result<LogResult> log(Repo& repo, const LogRequest& req) {
  std::optional<Result<LogResult>> out;
  with_index_repair(repo.impl(), [&] { out.emplace(log_once(repo, req)); });
  return std::move(*out);
}

namespace {
Result<LogResult> log_once(Repo& repo, const LogRequest& req) {
  RepoImpl& r = repo.impl();
  LogResult out;
  if (!req.event.empty() && !format::is_event_kind(req.event)) {
    std::string kinds;
    for (auto k : format::event_kinds()) kinds += (kinds.empty() ? "" : ", ") + std::string(k);
    return Error::invalid("unknown event kind '" + req.event + "'", "use one of: " + kinds);
  }
  if (req.branch.empty()) {
    SKL_TRY(std::string b, r.head_branch_ref());
    out.branch_ref = b;
  } else {
    out.branch_ref = "refs/heads/" + req.branch;
    if (!r.ref_target(out.branch_ref))
      return Error::not_found("no branch named '" + req.branch + "'", "run 'skl branch' to list the branches");
  }
  Index& index = r.updated_index();
  LogQuery q;
  q.ref = out.branch_ref;
  q.event = req.event;
  q.limit = req.limit;
  q.with_body = req.with_body;
  if (!req.skill.empty()) {
    SKL_TRY_STATUS(format::check_skill_name(req.skill));
    auto id = index.skill_id_for_name(out.branch_ref, req.skill);
    if (!id) return Error::not_found("no skill named '" + req.skill + "'", "run 'skl status' to list the skills");
    q.skill_id = *id;
  }
  out.rows = index.log(q);
  out.head = index.built_from(out.branch_ref);
  out.commit_count = index.commit_count();
  return out;
}
}  // namespace

Result<SkillDiff> diff_skill(Repo& repo, const SkillRef& from_ref, const SkillRef& to_ref, bool from_previous) {
  SkillDiff d;
  SKL_TRY(SkillVersion to, resolve_skill(repo, to_ref));
  SkillRef f = from_ref;
  if (from_previous) {
    if (to.version <= 1)
      return Error::invalid("skill '" + to.name + "' has no version before this one",
                            "compare two revisions with 'skl diff " + to.name + "@A " + to.name + "@B'");
    f.rev = std::to_string(to.version - 1);
  }
  SKL_TRY(SkillVersion from, resolve_skill(repo, f));
  d.from = std::move(from);
  d.to = std::move(to);
  d.from_path = format::skill_source_path(d.from.name);  // libgit2 adds the a/ and b/ prefixes
  d.to_path = format::skill_source_path(d.to.name);

  git_diff_options opts = GIT_DIFF_OPTIONS_INIT;
  opts.context_lines = 3;
  git_patch* raw = nullptr;
  git::check(git_patch_from_buffers(&raw, d.from.source.data(), d.from.source.size(), d.from_path.c_str(),
                                    d.to.source.data(), d.to.source.size(), d.to_path.c_str(), &opts),
             "computing the diff");
  git::Patch patch(raw);
  if (!patch) return d;  // identical
  git_buf buf = GIT_BUF_INIT;
  git::check(git_patch_to_buf(&buf, patch.get()), "formatting the diff");
  d.patch.assign(buf.ptr, buf.size);
  git_buf_dispose(&buf);
  size_t context = 0;
  git_patch_line_stats(&context, &d.added, &d.removed, patch.get());
  for (size_t h = 0; h < git_patch_num_hunks(patch.get()); ++h) {
    const git_diff_hunk* hunk = nullptr;
    size_t n = 0;
    git::check(git_patch_get_hunk(&hunk, &n, patch.get(), h), "reading the diff");
    DiffHunk out{std::string(hunk->header, hunk->header_len), {}};
    while (!out.header.empty() && out.header.back() == '\n') out.header.pop_back();
    for (size_t l = 0; l < n; ++l) {
      const git_diff_line* line = nullptr;
      git::check(git_patch_get_line_in_hunk(&line, patch.get(), h, l), "reading the diff");
      std::string content(line->content, line->content_len);
      if (!content.empty() && content.back() == '\n') content.pop_back();
      char origin = line->origin == GIT_DIFF_LINE_ADDITION ? '+' : line->origin == GIT_DIFF_LINE_DELETION ? '-' : ' ';
      if (line->origin == GIT_DIFF_LINE_CONTEXT || origin != ' ') out.lines.push_back({origin, content});
    }
    d.hunks.push_back(std::move(out));
  }
  return d;
}

}  // namespace skl::engine
