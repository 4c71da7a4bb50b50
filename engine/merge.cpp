#include "engine/merge.h"

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>

#include "engine/index.h"
#include "engine/lock.h"
#include "engine/repo_impl.h"

namespace skl::engine {
namespace fs = std::filesystem;
namespace {

constexpr int k_merge_state_format = 1;

std::string state_path(RepoImpl& r) { return r.skl_dir + "merge.json"; }

struct Side {
  bool present = false;
  std::string name;
  git_oid py{}, json{};
};

bool same_side(const Side& a, const Side& b) {
  if (a.present != b.present) return false;
  if (!a.present) return true;
  return a.name == b.name && git_oid_equal(&a.py, &b.py) && git_oid_equal(&a.json, &b.json);
}

std::map<std::string, Side> sides(const TreeSkills& t) {
  std::map<std::string, Side> out;
  for (const auto& s : t.skills) out[s.meta.id] = {true, s.meta.name, s.source_blob, s.meta_blob};
  return out;
}

struct StoredConflict {
  std::string id, name, reason;
  bool resolved = false;
  std::string resolution;  // blob of the resolved source
  std::string meta;        // blob of the skills/<name>.json to use
  std::string base_source, ours_source, theirs_source;  // blobs, may be empty
};

struct StoredState {
  std::string ours, theirs, theirs_label, branch, message, partial_tree;
  std::vector<StoredConflict> conflicts;
  std::vector<std::string> path_conflicts;  // non-skill files in conflict
};

format::Json to_json(const StoredState& s) {
  format::Json cs = format::Json::array();
  for (const auto& c : s.conflicts)
    cs.push_back({{"id", c.id}, {"name", c.name}, {"reason", c.reason}, {"resolved", c.resolved},
                  {"resolution", c.resolution}, {"meta", c.meta}, {"base", c.base_source},
                  {"ours", c.ours_source}, {"theirs", c.theirs_source}});
  return {{"format_version", k_merge_state_format}, {"ours", s.ours}, {"theirs", s.theirs},
          {"theirs_label", s.theirs_label}, {"branch", s.branch}, {"message", s.message},
          {"partial_tree", s.partial_tree}, {"conflicts", cs}, {"path_conflicts", s.path_conflicts}};
}

std::optional<StoredState> load_state(RepoImpl& r) {
  std::ifstream in(state_path(r));
  if (!in) return std::nullopt;
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  auto j = format::Json::parse(text, nullptr, false);
  if (j.is_discarded() || !j.is_object()) throw Fatal("merge state " + state_path(r) + " is not valid JSON; remove it to abandon the merge");
  StoredState s;
  try {
    s.ours = j.at("ours");
    s.theirs = j.at("theirs");
    s.theirs_label = j.at("theirs_label");
    s.branch = j.at("branch");
    s.message = j.at("message");
    s.partial_tree = j.at("partial_tree");
    for (const auto& c : j.at("conflicts"))
      s.conflicts.push_back({c.at("id"), c.at("name"), c.at("reason"), c.at("resolved"), c.at("resolution"),
                             c.at("meta"), c.at("base"), c.at("ours"), c.at("theirs")});
    for (const auto& p : j.at("path_conflicts")) s.path_conflicts.push_back(p);
  } catch (const format::Json::exception& e) {
    throw Fatal("merge state " + state_path(r) + " is damaged (" + e.what() + "); remove it to abandon the merge");
  }
  return s;
}

Status save_state(RepoImpl& r, const StoredState& s) {
  std::string path = state_path(r), tmp = path + ".tmp";
  {
    std::ofstream out(tmp, std::ios::trunc);
    out << format::canonical(to_json(s));
    if (!out.flush()) return Error::environment("cannot write " + tmp);
  }
  std::error_code ec;
  fs::rename(tmp, path, ec);
  if (ec) return Error::environment("cannot write " + path + ": " + ec.message());
  return ok();
}

Result<git_oid> resolve_commit(RepoImpl& r, const std::string& rev) {
  git_object* obj = nullptr;
  if (git_revparse_single(&obj, r.raw(), rev.c_str()) < 0)
    return Error::not_found("unknown revision '" + rev + "'", "run 'skl branch' to list the branches");
  git::Object o(obj);
  git_object* peeled = nullptr;
  if (git_object_peel(&peeled, o.get(), GIT_OBJECT_COMMIT) < 0) return Error::invalid("'" + rev + "' is not a commit");
  git_oid id = *git_object_id(peeled);
  git_object_free(peeled);
  return id;
}

git::Tree tree_of(RepoImpl& r, const git_oid& commit) {
  git::Commit c = git::lookup_commit(r.raw(), commit);
  return git::commit_tree(c.get());
}

// Every record a merge brings in is read before the branch moves: a bad record from someone
// else's branch is an error here, not a surprise later.
Status validate_changed_records(RepoImpl& r, const git_tree* ours, const git_tree* result) {
  git_diff* raw = nullptr;
  git::check(git_diff_tree_to_tree(&raw, r.raw(), const_cast<git_tree*>(ours), const_cast<git_tree*>(result), nullptr), "comparing trees");
  std::unique_ptr<git_diff, void (*)(git_diff*)> diff(raw, git_diff_free);
  for (size_t i = 0; i < git_diff_num_deltas(diff.get()); ++i) {
    const git_diff_delta* d = git_diff_get_delta(diff.get(), i);
    if (d->status == GIT_DELTA_DELETED) continue;
    std::string path = d->new_file.path;
    if (path.size() < 5 || path.compare(path.size() - 5, 5, ".json") != 0) continue;
    SKL_TRY_STATUS(format::validate_record(path, git::read_blob(r.raw(), d->new_file.id)));
  }
  return ok();
}

std::vector<std::string> changed_skill_names(RepoImpl& r, const git_tree* from, const git_tree* to) {
  auto a = sides(r.read_skills(from));
  auto b = sides(r.read_skills(to));
  std::set<std::string> names;
  for (const auto& [id, s] : b)
    if (!a.count(id) || !same_side(a[id], s)) names.insert(s.name);
  for (const auto& [id, s] : a)
    if (!b.count(id)) names.insert(s.name);
  return {names.begin(), names.end()};
}

format::CommitMessage merge_message(const std::string& label, const std::string& branch, const std::string& body,
                                    const std::vector<std::string>& skills) {
  format::CommitMessage m;
  m.subject = "merge " + label + " into " + branch;
  m.body = body;
  m.add(format::k_trailer_event, "merge");
  for (const auto& s : skills) m.add(format::k_trailer_skill, s);
  return m;
}

struct MergedSkill {
  std::string name, source, meta;
};

// A skill changed on both sides merges only when the changes are to different parts: its name
// (skl mv) on one side, its source or record on the other. Sources are compared with the def
// line normalised, so a rename alone is not a source change. Otherwise `reason` says why not.
std::optional<MergedSkill> merge_renamed(RepoImpl& r, const Side& b, const Side& o, const Side& t, std::string& reason) {
  reason = "changed on both sides";
  if (!b.present || !o.present || !t.present) return std::nullopt;
  const std::string k_neutral = "skl_merge_neutral_name";
  auto norm = [&](const Side& s) { return rename_def(git::read_blob(r.raw(), s.py), s.name, k_neutral); };
  std::string src_b = norm(b), src_o = norm(o), src_t = norm(t);
  std::string name;
  if (o.name == b.name) name = t.name;
  else if (t.name == b.name || o.name == t.name) name = o.name;
  else {
    reason = "renamed differently on both sides ('" + o.name + "', '" + t.name + "')";
    return std::nullopt;
  }
  const Side* source_side = nullptr;
  if (src_o == src_b) source_side = &t;
  else if (src_t == src_b || src_o == src_t) source_side = &o;
  else return std::nullopt;
  // The record: the side that did not only rename decides status and description.
  bool o_meta_changed = !git_oid_equal(&o.json, &b.json) && o.name == b.name;
  bool t_meta_changed = !git_oid_equal(&t.json, &b.json) && t.name == b.name;
  if (o_meta_changed && t_meta_changed) return std::nullopt;
  const Side& meta_side = t_meta_changed ? t : (o_meta_changed ? o : *source_side);
  auto j = format::parse_json(git::read_blob(r.raw(), meta_side.json), "skills/" + meta_side.name + ".json");
  if (!j) return std::nullopt;
  auto meta = format::skill_meta_from_json(*j, "skills/" + meta_side.name + ".json");
  if (!meta) return std::nullopt;
  meta->name = name;
  std::string source = source_side == &o ? src_o : src_t;
  return MergedSkill{name, rename_def(source, k_neutral, name), format::canonical(format::to_json(*meta))};
}

// Two different skills (ids) would have one name after the merge: no edit can resolve that.
constexpr std::string_view k_name_clash = "two skills are named '";
std::string name_clash_reason(const std::string& name) { return std::string(k_name_clash) + name + "'"; }
bool is_name_clash(const std::string& reason) { return reason.rfind(k_name_clash, 0) == 0; }

std::string short_branch(const std::string& ref) {
  return ref.rfind("refs/heads/", 0) == 0 ? ref.substr(11) : ref;
}

}  // namespace

// ---- branches ---------------------------------------------------------------------------------

Status check_branch_name(const std::string& name) {
  int valid = 0;
  std::string full = "refs/heads/" + name;
  if (name.empty() || git_reference_name_is_valid(&valid, full.c_str()) < 0 || !valid || name == "HEAD" ||
      name[0] == '-')
    return Error::invalid("'" + name + "' is not a valid branch name",
                          "use letters, digits, '-', '_', '/' and '.', without spaces, '..', '~', '^' or ':'");
  return ok();
}

Result<std::vector<BranchInfo>> list_branches(Repo& repo) {
  RepoImpl& r = repo.impl();
  std::string current;
  if (auto b = r.head_branch_ref()) current = *b;
  std::vector<BranchInfo> out;
  for (const auto& [name, oid] : r.read_view().refs) {
    if (name.rfind("refs/heads/", 0) != 0) continue;
    git::Commit c = git::lookup_commit(r.raw(), *git::parse_oid(oid));
    out.push_back({name.substr(11), oid, git_commit_summary(c.get()), name == current});
  }
  return out;
}

Result<BranchInfo> create_branch(Repo& repo, const std::string& name, const std::string& start) {
  SKL_TRY_STATUS(check_branch_name(name));
  RepoImpl& r = repo.impl();
  SKL_TRY(git_oid target, resolve_commit(r, start.empty() ? "HEAD" : start));
  BranchInfo info;
  SKL_TRY_STATUS(r.write_op("branch", "branch " + name, [&](Writer& w) -> Status {
    std::string ref = "refs/heads/" + name;
    if (r.ref_target(ref)) return Error::invalid("a branch named '" + name + "' already exists");
    SKL_TRY_STATUS(w.set_ref(ref, target, std::nullopt, "skl branch " + name));
    git::Commit c = git::lookup_commit(r.raw(), target);
    info = {name, git::hex(target), git_commit_summary(c.get()), false};
    return ok();
  }));
  return info;
}

Status delete_branch(Repo& repo, const std::string& name, bool force) {
  SKL_TRY_STATUS(check_branch_name(name));
  RepoImpl& r = repo.impl();
  return r.write_op("branch", "delete branch " + name, [&](Writer& w) -> Status {
    std::string ref = "refs/heads/" + name;
    auto tip = r.ref_target(ref);
    if (!tip) return Error::not_found("no branch named '" + name + "'", "run 'skl branch' to list the branches");
    if (ref == w.branch_ref()) return Error::invalid("cannot delete the current branch '" + name + "'", "switch to another branch first");
    auto head = r.head_commit();
    if (!force && head && !git_oid_equal(&*tip, &*head) && git_graph_descendant_of(r.raw(), &*head, &*tip) != 1)
      return Error::invalid("branch '" + name + "' is not merged into '" + short_branch(w.branch_ref()) + "'",
                            "merge it first, or delete it anyway with 'skl branch -D " + name + "' (undo with 'skl undo')");
    return w.set_ref(ref, std::nullopt, tip, "skl branch -d " + name);
  });
}

Result<BranchInfo> switch_branch(Repo& repo, const std::string& name, bool create) {
  SKL_TRY_STATUS(check_branch_name(name));
  RepoImpl& r = repo.impl();
  if (merge_state(repo).in_progress)
    return Error::conflict("a merge is in progress", "finish it with 'skl merge --continue' or 'skl merge --abort' first");
  std::string ref = "refs/heads/" + name;
  BranchInfo info;
  SKL_TRY_STATUS(r.write_op("switch", "switch to " + name, [&](Writer& w) -> Status {
    auto tip = r.ref_target(ref);
    if (create) {
      if (tip) return Error::invalid("a branch named '" + name + "' already exists", "switch to it with 'skl switch " + name + "'");
      if (!w.tip()) return Error::invalid("the current branch has no commits");
      SKL_TRY_STATUS(w.set_ref(ref, *w.tip(), std::nullopt, "skl switch -c " + name));
      tip = w.tip();
    } else if (!tip) {
      return Error::not_found("no branch named '" + name + "'", "create it with 'skl switch -c " + name + "'");
    }
    if (ref == w.branch_ref() && !create) return Error::invalid("already on '" + name + "'");
    SKL_TRY_STATUS(w.set_head(ref));
    git::Commit c = git::lookup_commit(r.raw(), *tip);
    info = {name, git::hex(*tip), git_commit_summary(c.get()), true};
    return ok();
  }));
  return info;
}

// ---- merge ------------------------------------------------------------------------------------

MergeState merge_state(Repo& repo) {
  MergeState out;
  auto s = load_state(repo.impl());
  if (!s) return out;
  out.in_progress = true;
  out.ours = s->ours;
  out.theirs = s->theirs;
  out.theirs_label = s->theirs_label;
  for (const auto& c : s->conflicts) out.conflicts.push_back({c.name, c.reason, c.resolved});
  for (const auto& p : s->path_conflicts) out.conflicts.push_back({p, "file changed on both sides", false});
  return out;
}

Result<MergeResult> merge(Repo& repo, const std::string& rev, const std::string& message, bool no_ff) {
  RepoImpl& r = repo.impl();
  if (merge_state(repo).in_progress)
    return Error::conflict("a merge is already in progress", "finish it with 'skl merge --continue' or 'skl merge --abort'");
  SKL_TRY(std::string branch, r.head_branch_ref());
  SKL_TRY(git_oid theirs, resolve_commit(r, rev));
  MergeResult result;
  result.theirs = git::hex(theirs);

  SKL_TRY_STATUS(r.write_op("merge", "merge " + rev, [&](Writer& w) -> Status {
    git_oid ours = *w.tip();
    if (git_oid_equal(&ours, &theirs) || git_graph_descendant_of(r.raw(), &ours, &theirs) == 1) {
      result.outcome = MergeResult::Outcome::up_to_date;
      return ok();
    }
    // Both trees before anything is written: a merge (or its conflict state) never starts from
    // a tree that could write outside the working tree.
    SKL_TRY_STATUS(r.check_checkout(theirs));
    SKL_TRY_STATUS(r.check_checkout(ours));
    git_oid base;
    int rc = git_merge_base(&base, r.raw(), &ours, &theirs);
    if (rc == GIT_ENOTFOUND)
      return Error::invalid("'" + rev + "' has no history in common with '" + short_branch(branch) + "'");
    git::check(rc, "finding the merge base");
    git::Tree ours_tree = tree_of(r, ours), theirs_tree = tree_of(r, theirs), base_tree = tree_of(r, base);

    if (git_oid_equal(&base, &ours) && !no_ff) {
      SKL_TRY_STATUS(validate_changed_records(r, ours_tree.get(), theirs_tree.get()));
      result.changed_skills = changed_skill_names(r, ours_tree.get(), theirs_tree.get());
      SKL_TRY_STATUS(w.set_ref(branch, theirs, ours, "skl merge " + rev + ": fast-forward"));
      result.outcome = MergeResult::Outcome::fast_forward;
      result.commit = git::hex(theirs);
      return ok();
    }

    // Files other than skills/: git's three-way merge.
    git_index* raw_index = nullptr;
    git::check(git_merge_trees(&raw_index, r.raw(), base_tree.get(), ours_tree.get(), theirs_tree.get(), nullptr),
               "merging trees");
    git::Index index(raw_index);
    std::vector<std::string> path_conflicts;
    {
      git_index_conflict_iterator* it = nullptr;
      git::check(git_index_conflict_iterator_new(&it, index.get()), "listing conflicts");
      const git_index_entry *a, *o, *t;
      std::set<std::string> paths;
      while (git_index_conflict_next(&a, &o, &t, it) == 0) {
        const git_index_entry* any = o ? o : (t ? t : a);
        std::string p = any->path;
        if (p.rfind("skills/", 0) != 0) paths.insert(p);
      }
      git_index_conflict_iterator_free(it);
      path_conflicts.assign(paths.begin(), paths.end());
    }
    // Drop skills/ from git's result: skills merge by stable id below.
    {
      std::vector<std::string> skill_paths;
      for (size_t i = 0; i < git_index_entrycount(index.get()); ++i) {
        const git_index_entry* e = git_index_get_byindex(index.get(), i);
        if (std::string(e->path).rfind("skills/", 0) == 0) skill_paths.push_back(e->path);
      }
      for (const auto& p : skill_paths) {
        git_index_conflict_remove(index.get(), p.c_str());
        git_index_remove_bypath(index.get(), p.c_str());
      }
      for (const auto& p : path_conflicts) {
        // Keep our side of a conflicting file in the partial tree; the conflict is listed.
        git_index_conflict_remove(index.get(), p.c_str());
        if (auto id = git::blob_id_at(ours_tree.get(), p)) {
          git_index_entry e{};
          e.mode = GIT_FILEMODE_BLOB;
          e.id = *id;
          e.path = p.c_str();
          git::check(git_index_add(index.get(), &e), "keeping " + p);
        }
      }
    }
    git_oid rest_tree;
    git::check(git_index_write_tree_to(&rest_tree, index.get(), r.raw()), "writing the merged tree");

    auto b = sides(r.read_skills(base_tree.get()));
    auto o = sides(r.read_skills(ours_tree.get()));
    auto t = sides(r.read_skills(theirs_tree.get()));
    std::set<std::string> ids;
    for (const auto* m : {&b, &o, &t})
      for (const auto& [id, s] : *m) ids.insert(id);
    std::vector<FileEdit> edits;
    std::vector<StoredConflict> conflicts;
    std::map<std::string, std::string> name_owner;  // result name → id
    auto add = [&](const Side& s) {
      edits.push_back({format::skill_source_path(s.name), git::read_blob(r.raw(), s.py)});
      edits.push_back({format::skill_meta_path(s.name), git::read_blob(r.raw(), s.json)});
    };
    for (const auto& id : ids) {
      Side sb = b.count(id) ? b[id] : Side{}, so = o.count(id) ? o[id] : Side{}, st = t.count(id) ? t[id] : Side{};
      const Side* take = nullptr;
      std::string reason;
      if (same_side(so, st)) take = &so;
      else if (same_side(so, sb)) take = &st;
      else if (same_side(st, sb)) take = &so;
      else if (!so.present) reason = "removed here, changed on " + rev;
      else if (!st.present) reason = "changed here, removed on " + rev;
      else if (!sb.present) reason = "added on both sides with different sources";
      else if (auto merged = merge_renamed(r, sb, so, st, reason)) {
        // One side renamed the skill, the other changed its source (or its record): both apply.
        if (!name_owner.count(merged->name)) {
          name_owner[merged->name] = id;
          edits.push_back({format::skill_source_path(merged->name), merged->source});
          edits.push_back({format::skill_meta_path(merged->name), merged->meta});
          continue;
        }
        reason = name_clash_reason(merged->name);
      }
      if (take) {
        if (!take->present) continue;
        if (name_owner.count(take->name)) {
          reason = name_clash_reason(take->name);
        } else {
          name_owner[take->name] = id;
          add(*take);
          continue;
        }
      }
      const Side& keep = so.present ? so : st;
      // The partial tree holds our side until resolved, unless another skill has the name there.
      bool clash = name_owner.count(keep.name) > 0;
      StoredConflict c;
      c.id = id;
      c.name = keep.name;
      c.reason = clash ? name_clash_reason(keep.name) : reason;
      c.meta = git::hex(keep.json);
      c.base_source = sb.present ? git::hex(sb.py) : "";
      c.ours_source = so.present ? git::hex(so.py) : "";
      c.theirs_source = st.present ? git::hex(st.py) : "";
      conflicts.push_back(c);
      if (!clash) {
        name_owner[keep.name] = id;
        add(keep);
      }
    }
    git::Tree rest = git::lookup_tree(r.raw(), rest_tree);
    git_oid merged_tree = build_tree(r.raw(), rest.get(), edits);
    git::Tree merged = git::lookup_tree(r.raw(), merged_tree);
    SKL_TRY_STATUS(validate_changed_records(r, ours_tree.get(), merged.get()));

    result.changed_skills = changed_skill_names(r, ours_tree.get(), merged.get());
    if (!conflicts.empty() || !path_conflicts.empty()) {
      StoredState s{git::hex(ours), git::hex(theirs), rev, branch, message, git::hex(merged_tree), conflicts, path_conflicts};
      SKL_TRY_STATUS(save_state(r, s));
      result.outcome = MergeResult::Outcome::conflicts;
      for (const auto& c : conflicts) result.conflicts.push_back({c.name, c.reason, false});
      for (const auto& p : path_conflicts) result.conflicts.push_back({p, "file changed on both sides", false});
      return ok();
    }
    SKL_TRY(git_oid id, w.commit_tree(merged_tree, merge_message(rev, short_branch(branch), message, result.changed_skills),
                                      {theirs}));
    result.outcome = MergeResult::Outcome::merged;
    result.commit = git::hex(id);
    return ok();
  }));
  return result;
}

Result<std::string> conflict_text(Repo& repo, const std::string& name) {
  RepoImpl& r = repo.impl();
  auto s = load_state(r);
  if (!s) return Error::invalid("no merge in progress");
  for (const auto& c : s->conflicts) {
    if (c.name != name) continue;
    if (c.resolved) return git::read_blob(r.raw(), *git::parse_oid(c.resolution));
    auto text = [&](const std::string& blob) { return blob.empty() ? std::string() : git::read_blob(r.raw(), *git::parse_oid(blob)); };
    std::string base = text(c.base_source), ours = text(c.ours_source), theirs = text(c.theirs_source);
    git_merge_file_input in_base = GIT_MERGE_FILE_INPUT_INIT, in_ours = GIT_MERGE_FILE_INPUT_INIT,
                         in_theirs = GIT_MERGE_FILE_INPUT_INIT;
    std::string path = format::skill_source_path(name);
    in_base.ptr = base.data(); in_base.size = base.size(); in_base.path = path.c_str();
    in_ours.ptr = ours.data(); in_ours.size = ours.size(); in_ours.path = path.c_str();
    in_theirs.ptr = theirs.data(); in_theirs.size = theirs.size(); in_theirs.path = path.c_str();
    git_merge_file_options opts = GIT_MERGE_FILE_OPTIONS_INIT;
    std::string their_label = s->theirs_label;
    opts.ancestor_label = "base";
    opts.our_label = "ours";
    opts.their_label = their_label.c_str();
    git_merge_file_result res{};
    git::check(git_merge_file(&res, &in_base, &in_ours, &in_theirs, &opts), "preparing the conflict text");
    std::string out(res.ptr, res.len);
    git_merge_file_result_free(&res);
    return out;
  }
  return Error::conflict("a merge is in progress and '" + name + "' is not one of its conflicts",
                         "finish it with 'skl merge --continue' or 'skl merge --abort' first");
}

Result<CommitResult> resolve_conflict(Repo& repo, const std::string& name, const std::string& source) {
  RepoImpl& r = repo.impl();
  WriterLock lock;
  SKL_TRY_STATUS(lock.acquire(r.skl_dir + "lock", r.ctx.lock_timeout_ms));
  auto s = load_state(r);
  if (!s) return Error::invalid("no merge in progress");
  for (size_t start = 0; start < source.size();) {
    size_t nl = source.find('\n', start);
    std::string line = source.substr(start, nl == std::string::npos ? std::string::npos : nl - start);
    if (line.rfind("<<<<<<< ", 0) == 0 || line.rfind(">>>>>>> ", 0) == 0 || line == "=======")
      return Error::invalid("the new source of '" + name + "' still has conflict markers", "remove the <<<<<<<, ======= and >>>>>>> lines");
    if (nl == std::string::npos) break;
    start = nl + 1;
  }
  SKL_TRY_STATUS(check_skill_source(name, source, false));
  for (auto& c : s->conflicts) {
    if (c.name != name) continue;
    if (is_name_clash(c.reason))
      return Error::conflict(c.reason + " (different skills); an edit cannot resolve that",
                             "run 'skl merge --abort', rename one of them with 'skl mv' on its branch, and merge again");
    git_oid blob;
    git::check(git_blob_create_from_buffer(&blob, r.raw(), source.data(), source.size()), "writing the resolution");
    c.resolved = true;
    c.resolution = git::hex(blob);
    SKL_TRY_STATUS(save_state(r, *s));
    return CommitResult{"", "resolved " + name};
  }
  return Error::invalid("'" + name + "' is not in conflict");
}

Result<MergeResult> merge_continue(Repo& repo, const std::string& message) {
  RepoImpl& r = repo.impl();
  auto s = load_state(r);
  if (!s) return Error::invalid("no merge in progress", "start one with 'skl merge BRANCH'");
  if (!s->path_conflicts.empty())
    return Error::conflict("files other than skills are in conflict: " + s->path_conflicts.front() +
                               (s->path_conflicts.size() > 1 ? " and " + std::to_string(s->path_conflicts.size() - 1) + " more" : ""),
                           "skl cannot resolve them yet: run 'skl merge --abort', reconcile the branches, and merge again");
  std::vector<std::string> open;
  for (const auto& c : s->conflicts)
    if (!c.resolved) open.push_back(c.name);
  if (!open.empty()) {
    std::string list;
    for (const auto& n : open) list += (list.empty() ? "" : ", ") + n;
    return Error::conflict("unresolved conflicts remain: " + list, "resolve each with 'skl edit " + open.front() + "', then run 'skl merge --continue'");
  }
  MergeResult result;
  result.theirs = s->theirs;
  SKL_TRY_STATUS(r.write_op("merge", "merge " + s->theirs_label, [&](Writer& w) -> Status {
    if (w.branch_ref() != s->branch || git::hex(*w.tip()) != s->ours)
      return Error::conflict("the branch moved since the merge started", "run 'skl merge --abort' and merge again");
    std::vector<FileEdit> edits;
    for (const auto& c : s->conflicts)
      edits.push_back({format::skill_source_path(c.name), git::read_blob(r.raw(), *git::parse_oid(c.resolution))});
    git::Tree partial = git::lookup_tree(r.raw(), *git::parse_oid(s->partial_tree));
    git_oid tree = build_tree(r.raw(), partial.get(), edits);
    git::Tree ours_tree = w.tip_tree();
    git::Tree merged = git::lookup_tree(r.raw(), tree);
    result.changed_skills = changed_skill_names(r, ours_tree.get(), merged.get());
    std::string body = message.empty() ? s->message : message;
    SKL_TRY(git_oid id, w.commit_tree(tree, merge_message(s->theirs_label, short_branch(s->branch), body, result.changed_skills),
                                      {*git::parse_oid(s->theirs)}));
    result.commit = git::hex(id);
    result.outcome = MergeResult::Outcome::merged;
    std::error_code ec;
    fs::remove(state_path(r), ec);
    return ok();
  }));
  return result;
}

Status merge_abort(Repo& repo) {
  RepoImpl& r = repo.impl();
  WriterLock lock;
  SKL_TRY_STATUS(lock.acquire(r.skl_dir + "lock", r.ctx.lock_timeout_ms));
  if (!fs::exists(state_path(r))) return Error::invalid("no merge in progress");
  std::error_code ec;
  fs::remove(state_path(r), ec);
  if (ec) return Error::environment("cannot remove " + state_path(r) + ": " + ec.message());
  return ok();
}

}  // namespace skl::engine
