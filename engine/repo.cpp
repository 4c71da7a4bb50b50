#include "engine/repo.h"

#include <sys/stat.h>

#include <chrono>
#include <ctime>
#include <filesystem>
#include <thread>

#include <git2/sys/repository.h>

#include "engine/index.h"
#include "engine/lock.h"
#include "engine/repo_impl.h"

namespace skl::engine {
namespace fs = std::filesystem;

namespace {

std::string with_slash(std::string s) {
  if (!s.empty() && s.back() != '/') s.push_back('/');
  return s;
}

constexpr const char* k_ops_ref = "refs/skl/ops";

// Before retrying a ref update that failed on a lock: libgit2 1.5's refdb_fs drops a packed ref
// from its in-memory packed-refs cache before it tries to take packed-refs.lock, and keeps it
// dropped when that fails, so a retried delete of a packed branch "succeeds" without rewriting
// packed-refs and the branch lives on. A fresh refdb reads packed-refs from disk again.
void reopen_refdb(git_repository* repo) {
  git_refdb* db = nullptr;
  if (git_refdb_open(&db, repo) < 0) return;  // keep the old one; the retry reports any error
  git_repository_set_refdb(repo, db);
  git_refdb_free(db);
}

}  // namespace

std::string now_rfc3339() {
  std::time_t t = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

// ---- TreeSkills -------------------------------------------------------------------------------

const SkillFile* TreeSkills::by_name(std::string_view name) const {
  for (const auto& s : skills)
    if (s.meta.name == name) return &s;
  return nullptr;
}

const SkillFile* TreeSkills::by_id(std::string_view id) const {
  for (const auto& s : skills)
    if (s.meta.id == id) return &s;
  return nullptr;
}

// ---- Repo -------------------------------------------------------------------------------------

Repo::Repo(std::unique_ptr<RepoImpl> impl) : m_impl(std::move(impl)) {}
Repo::Repo(Repo&&) noexcept = default;
Repo& Repo::operator=(Repo&&) noexcept = default;
Repo::~Repo() = default;
RepoImpl::~RepoImpl() = default;

std::string Repo::workdir() const { return m_impl->workdir; }
std::string Repo::git_dir() const { return m_impl->git_dir; }

Result<std::string> Repo::current_branch() const {
  SKL_TRY(std::string ref, m_impl->head_branch_ref());
  return ref.substr(std::string("refs/heads/").size());
}

std::vector<Warning> Repo::take_warnings() {
  std::vector<Warning> w;
  w.swap(m_impl->warnings);
  return w;
}

static Result<std::unique_ptr<RepoImpl>> wrap(git_repository* raw, const OpContext& ctx) {
  auto impl = std::make_unique<RepoImpl>();
  impl->repo.reset(raw);
  impl->ctx = ctx;
  if (git_repository_is_bare(raw))
    return Error::invalid("'" + std::string(git_repository_path(raw)) + "' is a bare git repository",
                          "clone it with 'skl clone' to work on it");
  impl->workdir = with_slash(git_repository_workdir(raw));
  impl->git_dir = with_slash(git_repository_path(raw));
  impl->skl_dir = impl->git_dir + "skl/";
  return impl;
}

// .git/skl/ holds the writer lock, the index and the working-tree record. Created only once the
// repository is known to be a skl one: opening a plain git repository must leave it as it was.
static Status ensure_skl_dir(const RepoImpl& impl) {
  std::error_code ec;
  fs::create_directories(impl.skl_dir, ec);
  if (ec) return Error::environment("cannot create '" + impl.skl_dir + "': " + ec.message());
  return ok();
}

Result<Repo> Repo::init(const std::string& dir, const OpContext& ctx) {
  git::ensure_initialised();
  std::error_code ec;
  fs::path p = fs::absolute(dir, ec);
  if (fs::exists(p / ".git", ec))
    return Error::invalid("'" + p.string() + "' already holds a git repository",
                          "run 'skl status' there, or choose another directory");
  if (fs::exists(p, ec) && !fs::is_directory(p, ec))
    return Error::invalid("'" + p.string() + "' exists and is not a directory");
  git_repository_init_options opts = GIT_REPOSITORY_INIT_OPTIONS_INIT;
  opts.flags = GIT_REPOSITORY_INIT_MKPATH | GIT_REPOSITORY_INIT_NO_REINIT;
  opts.initial_head = "main";
  git_repository* raw = nullptr;
  int rc = git_repository_init_ext(&raw, p.c_str(), &opts);
  if (rc < 0) return git::error_from(rc, ErrorKind::environment, "cannot create a repository in '" + p.string() + "'");
  SKL_TRY(auto impl, wrap(raw, ctx));
  SKL_TRY_STATUS(ensure_skl_dir(*impl));

  format::CommitMessage msg;
  msg.subject = "init skill repository";
  msg.add(format::k_trailer_event, "init");
  std::string config = format::canonical(format::to_json(format::RepoConfig{}));
  SKL_TRY_STATUS(impl->write_op("init", "init skill repository", [&](Writer& w) -> Status {
    SKL_TRY_STATUS(w.commit({{format::k_config_path, config}}, msg));
    return ok();
  }));
  return Repo(std::move(impl));
}

Result<Repo> Repo::open(const std::string& start_dir, const OpContext& ctx) {
  git::ensure_initialised();
  git_repository* raw = nullptr;
  int rc = git_repository_open_ext(&raw, start_dir.c_str(), 0, nullptr);
  std::error_code ec;
  std::string where = fs::absolute(start_dir, ec).string();
  if (rc == GIT_ENOTFOUND)
    return Error::invalid("not a skl repository (or any parent directory): " + where,
                          "run 'skl init' to create one, or 'skl clone URL' to copy one");
  if (rc < 0) return git::error_from(rc, ErrorKind::invalid, "cannot open the repository at " + where);
  SKL_TRY(auto impl, wrap(raw, ctx));
  auto head = impl->head_commit();
  if (!head)
    return Error::invalid("'" + impl->workdir + "' is a git repository without commits, not a skl repository",
                          "run 'skl init' in a new directory");
  git::Commit c = git::lookup_commit(impl->raw(), *head);
  git::Tree t = git::commit_tree(c.get());
  if (!git::blob_id_at(t.get(), format::k_config_path))
    return Error::invalid("'" + impl->workdir + "' is a git repository but not a skl repository (no skl.json at HEAD)",
                          "run 'skl init' in a new directory to start a skill repository");
  SKL_TRY_STATUS(ensure_skl_dir(*impl));
  return Repo(std::move(impl));
}

// ---- RepoImpl: reading --------------------------------------------------------------------------

Result<std::string> RepoImpl::head_branch_ref() const {
  git_reference* raw = nullptr;
  int rc = git_reference_lookup(&raw, repo.get(), "HEAD");
  git::check(rc, "reading HEAD");
  git::Reference head(raw);
  if (git_reference_type(head.get()) != GIT_REFERENCE_SYMBOLIC)
    return Error::invalid("HEAD is detached (not on a branch)", "switch to a branch with 'skl switch NAME'");
  std::string target = git_reference_symbolic_target(head.get());
  if (target.rfind("refs/heads/", 0) != 0)
    return Error::invalid("HEAD points at '" + target + "', not a branch", "switch to a branch with 'skl switch NAME'");
  return target;
}

std::optional<git_oid> RepoImpl::ref_target(const std::string& name) const {
  git_oid oid;
  if (git_reference_name_to_id(&oid, repo.get(), name.c_str()) < 0) return std::nullopt;
  return oid;
}

std::optional<git_oid> RepoImpl::head_commit() const { return ref_target("HEAD"); }

View RepoImpl::read_view() const {
  View v;
  git_reference_iterator* raw_it = nullptr;
  git::check(git_reference_iterator_new(&raw_it, repo.get()), "listing refs");
  git::ReferenceIterator it(raw_it);
  git_reference* raw = nullptr;
  while (git_reference_next(&raw, it.get()) == 0) {
    git::Reference r(raw);
    std::string name = git_reference_name(r.get());
    if (name == k_ops_ref || git_reference_type(r.get()) != GIT_REFERENCE_DIRECT) continue;
    v.refs[name] = git::hex(*git_reference_target(r.get()));
  }
  git_reference* head_raw = nullptr;
  if (git_reference_lookup(&head_raw, repo.get(), "HEAD") == 0) {
    git::Reference head(head_raw);
    v.head = git_reference_type(head.get()) == GIT_REFERENCE_SYMBOLIC ? git_reference_symbolic_target(head.get())
                                                                       : git::hex(*git_reference_target(head.get()));
  }
  return v;
}

TreeSkills RepoImpl::read_skills(const git_tree* tree) const {
  TreeSkills out;
  auto sub = git::subtree_id(tree, "skills");
  if (!sub) return out;
  git::Tree skills = git::lookup_tree(repo.get(), *sub);
  size_t n = git_tree_entrycount(skills.get());
  for (size_t i = 0; i < n; ++i) {
    const git_tree_entry* e = git_tree_entry_byindex(skills.get(), i);
    std::string fname = git_tree_entry_name(e);
    if (fname.size() < 6 || fname.substr(fname.size() - 5) != ".json" || git_tree_entry_type(e) != GIT_OBJECT_BLOB)
      continue;
    std::string path = "skills/" + fname;
    std::string text = git::read_blob(repo.get(), *git_tree_entry_id(e));
    auto j = format::parse_json(text, path);
    if (!j) {
      out.problems.push_back(j.error().message);
      continue;
    }
    auto meta = format::skill_meta_from_json(*j, path);
    if (!meta) {
      out.problems.push_back(meta.error().message);
      continue;
    }
    if (format::skill_meta_path(meta->name) != path) {
      out.problems.push_back(path + ": $.name: '" + meta->name + "' does not match the file name");
      continue;
    }
    SkillFile f;
    f.meta = std::move(*meta);
    f.meta_blob = *git_tree_entry_id(e);
    std::string py = fname.substr(0, fname.size() - 5) + ".py";
    const git_tree_entry* pe = git_tree_entry_byname(skills.get(), py.c_str());
    if (!pe || git_tree_entry_type(pe) != GIT_OBJECT_BLOB) {
      out.problems.push_back("skills/" + py + ": missing (its record skills/" + fname + " exists)");
      continue;
    }
    f.source_blob = *git_tree_entry_id(pe);
    f.source = git::read_blob(repo.get(), f.source_blob);
    out.skills.push_back(std::move(f));
  }
  return out;  // git trees are sorted by name, so skills are too
}

git::Signature RepoImpl::signature() const {
  git_signature* raw = nullptr;
  if (ctx.identity && git_signature_now(&raw, ctx.identity->name.c_str(), ctx.identity->email.c_str()) == 0)
    return git::Signature(raw);
  if (git_signature_default(&raw, repo.get()) == 0) return git::Signature(raw);
  git::check(git_signature_now(&raw, "skl", "skl@localhost"), "creating a signature");
  return git::Signature(raw);
}

TreeChecker& RepoImpl::trees() {
  if (!tree_checker) tree_checker = std::make_unique<TreeChecker>(raw());
  return *tree_checker;
}

Status RepoImpl::check_checkout(const git_oid& commit) {
  git_commit* raw_commit = nullptr;
  if (git_commit_lookup(&raw_commit, raw(), &commit) < 0)
    return Error::invalid("commit " + git::hex(commit).substr(0, 7) + " cannot be read: " + git::last_error_message());
  git::Commit c(raw_commit);
  auto bad = trees().check(*git_commit_tree_id(c.get()), 1);
  if (bad.empty()) return ok();
  return Error::invalid(unsafe_path_message(commit, bad.front()),
                        "nothing was changed: skl never checks out such a tree; 'skl fsck' lists every unsafe path "
                        "(see docs/SECURITY.md)");
}

Index& RepoImpl::updated_index() {
  if (!index) index = std::make_unique<Index>(*this);
  index->update();
  return *index;
}

// ---- trees and refs ---------------------------------------------------------------------------

git_oid build_tree(git_repository* repo, const git_tree* base, const std::vector<FileEdit>& edits) {
  std::vector<git_tree_update> updates;
  updates.reserve(edits.size());
  for (const auto& e : edits) {
    git_tree_update u{};
    u.path = e.path.c_str();
    if (e.content) {
      u.action = GIT_TREE_UPDATE_UPSERT;
      u.filemode = GIT_FILEMODE_BLOB;
      git::check(git_blob_create_from_buffer(&u.id, repo, e.content->data(), e.content->size()), "writing " + e.path);
    } else {
      if (!base || !git::blob_id_at(base, e.path)) continue;  // removing what is not there is a no-op
      u.action = GIT_TREE_UPDATE_REMOVE;
    }
    updates.push_back(u);
  }
  git_oid out;
  if (!base) {
    // libgit2 needs a baseline tree: start from the empty tree.
    git_treebuilder* tb = nullptr;
    git::check(git_treebuilder_new(&tb, repo, nullptr), "creating a tree");
    git_oid empty;
    int rc = git_treebuilder_write(&empty, tb);
    git_treebuilder_free(tb);
    git::check(rc, "writing the empty tree");
    git::Tree t = git::lookup_tree(repo, empty);
    git::check(git_tree_create_updated(&out, repo, t.get(), updates.size(), updates.data()), "writing a tree");
    return out;
  }
  // libgit2 1.5 takes a non-const baseline but does not modify it.
  git::check(git_tree_create_updated(&out, repo, const_cast<git_tree*>(base), updates.size(), updates.data()), "writing a tree");
  return out;
}

Writer::Writer(RepoImpl& r, std::string branch_ref, std::optional<git_oid> tip)
    : m_r(r), m_branch_ref(std::move(branch_ref)), m_tip(tip) {}

git::Commit Writer::tip_commit() const { return m_tip ? git::lookup_commit(m_r.raw(), *m_tip) : git::Commit(); }

git::Tree Writer::tip_tree() const {
  if (!m_tip) return git::Tree();
  git::Commit c = tip_commit();
  return git::commit_tree(c.get());
}

Result<git_oid> Writer::commit(const std::vector<FileEdit>& edits, const format::CommitMessage& message,
                               const std::vector<git_oid>& extra_parents, const git_tree* base_tree) {
  git::Tree tip = tip_tree();
  const git_tree* base = base_tree ? base_tree : tip.get();
  git_oid tree = build_tree(m_r.raw(), base, edits);
  if (extra_parents.empty() && tip && git_oid_equal(&tree, git_tree_id(tip.get())))
    return Error::invalid("nothing to commit: the change leaves the repository as it is");
  return commit_tree(tree, message, extra_parents);
}

Result<git_oid> Writer::commit_tree(const git_oid& tree_id, const format::CommitMessage& message,
                                    const std::vector<git_oid>& extra_parents) {
  // Checked here as well as in set_ref, so the error names the commit the path came from (the
  // branch tip, moved there by plain git) rather than a new commit nobody will see.
  if (!m_r.trees().safe(tree_id) && m_branch_ref.rfind("refs/heads/", 0) == 0) {
    if (m_tip) SKL_TRY_STATUS(m_r.check_checkout(*m_tip));
    auto bad = m_r.trees().check(tree_id, 1);
    return Error::invalid("the new commit would have an unsafe path '" + bad.front().path + "': " + bad.front().reason,
                          "nothing was changed; see docs/SECURITY.md");
  }
  git::Tree tree = git::lookup_tree(m_r.raw(), tree_id);
  std::vector<git::Commit> parents;
  if (m_tip) parents.push_back(tip_commit());
  for (const auto& p : extra_parents) parents.push_back(git::lookup_commit(m_r.raw(), p));
  std::vector<const git_commit*> raw_parents;
  for (const auto& p : parents) raw_parents.push_back(p.get());
  git::Signature sig = m_r.signature();
  std::string text = format::format_message(message);
  git_oid id;
  git::check(git_commit_create(&id, m_r.raw(), nullptr, sig.get(), sig.get(), "UTF-8", text.c_str(), tree.get(),
                               raw_parents.size(), raw_parents.data()),
             "writing a commit");
  SKL_TRY_STATUS(set_ref(m_branch_ref, id, m_tip, message.subject));
  m_tip = id;
  return id;
}

Status Writer::set_ref(const std::string& name, const std::optional<git_oid>& target,
                       const std::optional<git_oid>& expected, const std::string& log_message) {
  // A branch is what a working tree is written from (now, or after a switch): it never points at
  // a tree that could write outside it. Checked before the ref moves, so a refusal changes nothing.
  if (target && name.rfind("refs/heads/", 0) == 0) SKL_TRY_STATUS(m_r.check_checkout(*target));
  for (int attempt = 0;; ++attempt) {
    int rc = 0;
    if (!target) {
      git_reference* raw = nullptr;
      rc = git_reference_lookup(&raw, m_r.raw(), name.c_str());
      if (rc == GIT_ENOTFOUND) return ok();
      if (rc == 0) {
        git::Reference r(raw);
        if (expected && !git_oid_equal(git_reference_target(r.get()), &*expected)) rc = GIT_EMODIFIED;
        else rc = git_reference_delete(r.get());
      }
    } else {
      git_reference* raw = nullptr;
      if (expected)
        rc = git_reference_create_matching(&raw, m_r.raw(), name.c_str(), &*target, 1, &*expected, log_message.c_str());
      else
        rc = git_reference_create(&raw, m_r.raw(), name.c_str(), &*target, 0, log_message.c_str());
      git_reference_free(raw);
    }
    if (rc == 0) return ok();
    if (rc == GIT_ELOCKED && attempt < 100) {
      // A lock file left by a killed process: it is stale once we hold the writer lock and it has
      // aged past what a live plain-git writer needs.
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
      remove_stale_git_locks(m_r.git_dir, 1000);
      reopen_refdb(m_r.raw());
      continue;
    }
    if (rc == GIT_EMODIFIED || rc == GIT_EEXISTS)
      return Error::conflict("'" + name + "' was moved by another program while this operation ran",
                             "retry the command; nothing was changed");
    return git::error_from(rc, ErrorKind::environment, "cannot update '" + name + "'");
  }
}

Status Writer::set_head(const std::string& branch_ref) {
  if (auto tip = m_r.ref_target(branch_ref)) SKL_TRY_STATUS(m_r.check_checkout(*tip));
  for (int attempt = 0;; ++attempt) {
    int rc = git_repository_set_head(m_r.raw(), branch_ref.c_str());
    if (rc == 0) return ok();
    if (rc == GIT_ELOCKED && attempt < 100) {
      // HEAD.lock left by a killed process (see set_ref).
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
      remove_stale_git_locks(m_r.git_dir, 1000);
      reopen_refdb(m_r.raw());
      continue;
    }
    return git::error_from(rc, ErrorKind::environment, "cannot point HEAD at '" + branch_ref + "'");
  }
}

// ---- the write path ---------------------------------------------------------------------------

Status RepoImpl::write_op(const std::string& kind, const std::string& description,
                          const std::function<Status(Writer&)>& fn, const std::string& undoes) {
  WriterLock lock;
  SKL_TRY_STATUS(lock.acquire(skl_dir + "lock", ctx.lock_timeout_ms));
  remove_stale_git_locks(git_dir, 1000);

  View before = read_view();
  // Refs moved since the last recorded operation (plain git, or a skl killed between its ref
  // update and its op record): record that first, so undo never skips over it.
  SKL_TRY_STATUS(reconcile_op_log(before));

  std::string branch;
  if (auto b = head_branch_ref()) branch = *b;
  // A note on the tested commit moves no branch, so it is written on a detached HEAD too (what
  // many CI systems check out).
  else if (kind != "undo" && kind != "redo" && kind != "test-record") return b.error();
  std::optional<git_oid> old_tree;
  auto head = head_commit();
  if (head) {
    git::Commit c = git::lookup_commit(raw(), *head);
    old_tree = *git_commit_tree_id(c.get());
  }
  Writer w(*this, branch, head);
  Status st = fn(w);
  View after = read_view();
  if (after != before) SKL_TRY_STATUS(record_op(kind, st ? description : description + " (failed)", before, after, undoes));
  if (!st) return st;

  try {
    updated_index();
  } catch (const Fatal& e) {
    warn(std::string("the index could not be updated: ") + e.what(), "run 'skl index rebuild'");
  }
  if (auto new_head = head_commit()) {
    git::Commit c = git::lookup_commit(raw(), *new_head);
    sync_workdir(old_tree, *git_commit_tree_id(c.get()));
  }
  return ok();
}

}  // namespace skl::engine
