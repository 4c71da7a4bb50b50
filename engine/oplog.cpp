#include "engine/oplog.h"

#include <algorithm>
#include <filesystem>

#include "engine/repo_impl.h"

namespace skl::engine {
namespace {

constexpr const char* k_ops_ref = "refs/skl/ops";
constexpr int k_op_format = 1;

format::Json view_to_json(const View& v) { return {{"head", v.head}, {"refs", v.refs}}; }

View view_from_json(const format::Json& j) {
  View v;
  v.head = j.at("head").get<std::string>();
  for (const auto& [k, val] : j.at("refs").items()) v.refs[k] = val.get<std::string>();
  return v;
}

struct StoredOp {
  OpRecord rec;
  View before, after;
};

std::vector<RefChange> diff_views(const View& a, const View& b) {
  std::vector<RefChange> out;
  for (const auto& [name, oid] : a.refs) {
    auto it = b.refs.find(name);
    std::string after = it == b.refs.end() ? "" : it->second;
    if (after != oid) out.push_back({name, oid, after});
  }
  for (const auto& [name, oid] : b.refs)
    if (!a.refs.count(name)) out.push_back({name, "", oid});
  std::sort(out.begin(), out.end(), [](const RefChange& x, const RefChange& y) { return x.ref < y.ref; });
  return out;
}

StoredOp read_op(RepoImpl& r, const git_oid& id) {
  git::Commit c = git::lookup_commit(r.raw(), id);
  git::Tree t = git::commit_tree(c.get());
  auto text = git::read_blob_at(r.raw(), t.get(), "op.json");
  if (!text) throw Fatal("operation record " + git::hex(id) + " has no op.json");
  auto j = format::Json::parse(*text, nullptr, false);
  if (j.is_discarded() || !j.is_object()) throw Fatal("operation record " + git::hex(id) + " is not valid JSON");
  StoredOp op;
  try {
    op.rec.id = git::hex(id);
    op.rec.kind = j.at("kind").get<std::string>();
    op.rec.description = j.at("description").get<std::string>();
    op.rec.command = j.value("command", "");
    op.rec.user = j.value("user", "");
    op.rec.target = j.value("target", "");
    op.rec.time = git_commit_time(c.get());
    op.before = view_from_json(j.at("before"));
    op.after = view_from_json(j.at("after"));
  } catch (const format::Json::exception& e) {
    throw Fatal("operation record " + git::hex(id) + ": " + e.what());
  }
  op.rec.changes = diff_views(op.before, op.after);
  op.rec.head_before = op.before.head;
  op.rec.head_after = op.after.head;
  return op;
}

// Oldest first.
std::vector<StoredOp> read_chain(RepoImpl& r) {
  std::vector<StoredOp> ops;
  auto tip = r.ref_target(k_ops_ref);
  while (tip) {
    ops.push_back(read_op(r, *tip));
    git::Commit c = git::lookup_commit(r.raw(), *tip);
    if (git_commit_parentcount(c.get()) == 0) break;
    tip = *git_commit_parent_id(c.get(), 0);
  }
  std::reverse(ops.begin(), ops.end());
  return ops;
}

// The undo and redo stacks implied by the chain: indices into `ops`.
void stacks(const std::vector<StoredOp>& ops, std::vector<size_t>& done, std::vector<size_t>& undone) {
  auto find = [&](const std::string& id) -> size_t {
    for (size_t i = 0; i < ops.size(); ++i)
      if (ops[i].rec.id == id) return i;
    return ops.size();
  };
  for (size_t i = 0; i < ops.size(); ++i) {
    const auto& k = ops[i].rec.kind;
    if (k == "undo" || k == "redo") {
      size_t t = find(ops[i].rec.target);
      auto& from = k == "undo" ? done : undone;
      auto& to = k == "undo" ? undone : done;
      auto it = std::find(from.begin(), from.end(), t);
      if (it != from.end()) from.erase(it);
      if (t < ops.size()) to.push_back(t);
    } else {
      done.push_back(i);
      // A reconcile only records a change made outside skl; it leaves the redo stack alone, so a
      // redo that would overwrite that change is refused as "moved since" rather than forgotten.
      if (k != "reconcile") undone.clear();
    }
  }
}

std::string user_of(RepoImpl& r) {
  git::Signature sig = r.signature();
  return std::string(sig->name) + " <" + sig->email + ">";
}

// Undoes the last operation, or redoes the last undone one. The chain is read inside the
// operation, under the writer lock and after write_op recorded any change made outside skl (plain
// git, or a skl killed between its ref update and its op record): so undo takes back what really
// happened last, and another writer cannot slip in between choosing the operation and reversing it.
Result<UndoResult> undo_or_redo(Repo& repo, bool undoing, const std::string& expected_op) {
  RepoImpl& r = repo.impl();
  if (std::filesystem::exists(r.skl_dir + "merge.json"))
    return Error::conflict("a merge is in progress", "finish it with 'skl merge --continue' or 'skl merge --abort' first");
  UndoResult result;
  std::string kind = undoing ? "undo" : "redo";
  std::string description = kind, target;  // known once the body has read the chain
  SKL_TRY_STATUS(r.write_op(kind, description, [&](Writer& w) -> Status {
    auto chain = read_chain(r);
    std::vector<size_t> done, undone;
    stacks(chain, done, undone);
    // The first operation (init or clone) created the repository: there is nothing before it.
    if (undoing && done.size() <= 1) return Error::invalid("nothing to undo", "see 'skl op log'");
    if (!undoing && undone.empty())
      return Error::invalid("nothing to redo", "'skl redo' re-applies what 'skl undo' reversed");
    const StoredOp& op = chain[undoing ? done.back() : undone.back()];
    if (!expected_op.empty() && op.rec.id != expected_op)
      return Error::conflict("the repository moved: " + kind + " would now reverse '" + op.rec.description + "'",
                             "look at the operation log again ('skl op log'), then " + kind);
    result.undone = op.rec;
    description = kind + " " + op.rec.description;
    target = op.rec.id;
    const View& from = undoing ? op.after : op.before;
    const View& to = undoing ? op.before : op.after;
    View now = r.read_view();
    for (const auto& ch : diff_views(from, to)) {
      std::string current = now.refs.count(ch.ref) ? now.refs.at(ch.ref) : "";
      if (current != ch.before)
        return Error::conflict("cannot " + kind + " '" + op.rec.description + "': " + ch.ref + " has moved since",
                               "see 'skl op log'");
    }
    // Every branch it moves and the commit HEAD ends on are checked before the first ref moves
    // (Writer::set_ref checks each branch too, but only as it moves it): all or nothing.
    for (const auto& ch : diff_views(from, to))
      if (!ch.after.empty() && ch.ref.rfind("refs/heads/", 0) == 0) SKL_TRY_STATUS(r.check_checkout(*git::parse_oid(ch.after)));
    if (auto it = to.refs.find(to.head); it != to.refs.end()) SKL_TRY_STATUS(r.check_checkout(*git::parse_oid(it->second)));
    else if (auto id = git::parse_oid(to.head)) SKL_TRY_STATUS(r.check_checkout(*id));
    for (const auto& ch : diff_views(from, to)) {
      std::optional<git_oid> target_oid, expected;
      if (!ch.after.empty()) target_oid = git::parse_oid(ch.after);
      if (!ch.before.empty()) expected = git::parse_oid(ch.before);
      SKL_TRY_STATUS(w.set_ref(ch.ref, target_oid, expected, kind + ": " + op.rec.description));
      result.changes.push_back(ch);
    }
    if (from.head != to.head && !to.head.empty()) {
      if (to.head.rfind("refs/", 0) == 0) SKL_TRY_STATUS(w.set_head(to.head));
      else if (auto id = git::parse_oid(to.head)) git::check(git_repository_set_head_detached(r.raw(), &*id), "moving HEAD");
    }
    return ok();
  }, target));
  return result;
}

}  // namespace

Status RepoImpl::record_op(const std::string& kind, const std::string& description, const View& before,
                           const View& after, const std::string& target_op) {
  format::Json j = {{"format_version", k_op_format},
                    {"kind", kind},
                    {"description", description},
                    {"command", ctx.command_line},
                    {"user", user_of(*this)},
                    {"target", target_op},
                    {"before", view_to_json(before)},
                    {"after", view_to_json(after)}};
  std::string text = format::canonical(j);
  auto tip = ref_target(k_ops_ref);
  git_oid tree = build_tree(raw(), nullptr, {{"op.json", text}});
  git::Tree t = git::lookup_tree(raw(), tree);
  git::Signature sig = signature();
  git::Commit parent;
  if (tip) parent = git::lookup_commit(raw(), *tip);
  const git_commit* parents[1] = {parent.get()};
  std::string msg = kind + ": " + description + "\n";
  git_oid id;
  git::check(git_commit_create(&id, raw(), nullptr, sig.get(), sig.get(), "UTF-8", msg.c_str(), t.get(), tip ? 1 : 0,
                               parents),
             "writing an operation record");
  Writer w(*this, k_ops_ref, tip);
  return w.set_ref(k_ops_ref, id, tip, "skl op: " + kind);
}

Status RepoImpl::reconcile_op_log(const View& current) {
  auto tip = ref_target(k_ops_ref);
  View last;
  if (tip) last = read_op(*this, *tip).after;
  if (last == current) return ok();
  if (!tip && current.refs.empty()) return ok();  // a repository being created: nothing happened yet
  return record_op("reconcile", tip ? "refs changed outside skl" : "first operation log entry", last, current, "");
}

Result<std::vector<OpRecord>> op_log(Repo& repo, size_t limit) {
  auto chain = read_chain(repo.impl());
  std::vector<OpRecord> out;
  for (auto it = chain.rbegin(); it != chain.rend() && (limit == 0 || out.size() < limit); ++it) out.push_back(it->rec);
  return out;
}

Result<UndoResult> undo(Repo& repo, const std::string& expected_op) { return undo_or_redo(repo, true, expected_op); }

Result<UndoResult> redo(Repo& repo) { return undo_or_redo(repo, false, ""); }

Result<std::optional<OpRecord>> undo_target(Repo& repo) {
  auto chain = read_chain(repo.impl());
  std::vector<size_t> done, undone;
  stacks(chain, done, undone);
  if (done.size() <= 1) return std::optional<OpRecord>{};
  return std::optional<OpRecord>{chain[done.back()].rec};
}

}  // namespace skl::engine
