#include "engine/tree_check.h"

#include <string_view>
#include <unordered_set>

#include "repo_format/tree_path.h"

namespace skl::engine {
namespace {

std::string short_hex(const git_oid& id) { return git::hex(id).substr(0, 7); }

constexpr const char* k_too_deep = "directories nested more than 256 deep";
static_assert(TreeChecker::k_max_depth == 256, "k_too_deep names the limit");

}  // namespace

// Depth first, with an explicit stack rather than recursion: a hostile tree can nest as deep as
// its sender likes, and the walk stops at k_max_depth without having used the C++ stack for it.
const TreeChecker::Known& TreeChecker::walk(const git_oid& root) {
  if (auto it = m_known.find(root); it != m_known.end()) return it->second;
  git_odb* odb_raw = nullptr;
  git::check(git_repository_odb(&odb_raw, m_repo), "opening the object database");
  git::Odb odb(odb_raw);

  struct Frame {
    git_oid id;
    git::Tree tree;
    std::string name;  // its entry name in the parent (empty for the root)
    size_t next = 0;
    Known known;
    std::unordered_set<std::string_view> names;  // views into `tree`, which outlives them
  };
  auto add = [](Known& k, std::string_view name, std::string reason) {
    if (k.local.size() < k_max_problems) k.local.emplace_back(std::string(name), std::move(reason));
  };
  auto absorb = [](Known& parent, const std::string& name, const git_oid& id, const Known& child) {
    if (child.height + 1 > parent.height) parent.height = child.height + 1;
    if (child.problems() && parent.bad_children.size() < k_max_problems) parent.bad_children.emplace_back(name, id);
  };

  std::vector<Frame> stack;
  {
    git_tree* raw = nullptr;
    if (git_tree_lookup(&raw, m_repo, &root) < 0) {
      Known k;
      k.local.emplace_back("", "its tree " + short_hex(root) + " is missing or damaged");
      return m_known[root] = std::move(k);
    }
    stack.push_back(Frame{root, git::Tree(raw), "", 0, {}, {}});
  }
  // Where a walk that went too deep stopped: the first few directories, for the message.
  auto too_deep = [&](std::string_view last) -> const Known& {
    Known k;
    k.too_deep = true;
    k.height = k_max_depth + 1;
    std::string path;
    size_t shown = 0;
    for (size_t i = 1; i < stack.size() && shown < 3; ++i, ++shown) path += format::display_path(stack[i].name) + "/";
    path += shown < 3 ? format::display_path(last) : "...";
    k.deep_path = path;
    return m_known[root] = std::move(k);
  };

  while (true) {
    Frame& f = stack.back();
    if (f.next == git_tree_entrycount(f.tree.get())) {
      git_oid id = f.id;
      std::string name = std::move(f.name);
      Known done = std::move(f.known);
      stack.pop_back();
      const Known& stored = m_known[id] = std::move(done);
      if (stack.empty()) return stored;
      absorb(stack.back().known, name, id, stored);
      continue;
    }
    const git_tree_entry* e = git_tree_entry_byindex(f.tree.get(), f.next++);
    std::string_view name = git_tree_entry_name(e);
    auto mode = static_cast<unsigned>(git_tree_entry_filemode_raw(e));  // not normalised: 120755 is no file
    if (auto p = format::tree_entry_problem(name, mode)) {
      add(f.known, name, std::move(*p));
      continue;
    }
    if (!f.names.insert(name).second) {
      add(f.known, name, "a second entry of this name in its directory");
      continue;
    }
    const git_oid* id = git_tree_entry_id(e);
    if (mode != format::k_mode_tree) {
      // A sender can leave objects out of a pack: the file would fail half-way through a checkout.
      if (!git_odb_exists(odb.get(), id)) add(f.known, name, "a file whose content (blob " + short_hex(*id) + ") is missing");
      continue;
    }
    size_t depth = stack.size();  // of the entry: the root is at 0
    if (auto it = m_known.find(*id); it != m_known.end()) {
      if (it->second.too_deep || depth + it->second.height > k_max_depth) return too_deep(name);
      absorb(f.known, std::string(name), *id, it->second);
      continue;
    }
    if (depth > k_max_depth) return too_deep(name);
    git_tree* raw = nullptr;
    if (git_tree_lookup(&raw, m_repo, id) < 0) {
      add(f.known, name, "a directory whose tree " + short_hex(*id) + " is missing or damaged");
      continue;
    }
    stack.push_back(Frame{*id, git::Tree(raw), std::string(name), 0, {}, {}});  // `f` is not used after this
  }
}

void TreeChecker::collect(const Known& k, const std::string& prefix, size_t limit, std::vector<UnsafePath>& out) const {
  if (k.too_deep) {
    if (out.size() < limit) out.push_back({prefix + k.deep_path, k_too_deep});
    return;
  }
  for (const auto& [name, reason] : k.local) {
    if (out.size() >= limit) return;
    out.push_back({prefix + format::display_path(name), reason});
  }
  for (const auto& [name, id] : k.bad_children) {
    if (out.size() >= limit) return;
    collect(m_known.at(id), prefix + format::display_path(name) + "/", limit, out);
  }
}

std::vector<UnsafePath> TreeChecker::check(const git_oid& tree, size_t limit) {
  std::vector<UnsafePath> out;
  const Known& k = walk(tree);
  if (k.problems()) collect(k, "", limit, out);
  return out;
}

bool TreeChecker::safe(const git_oid& tree) { return !walk(tree).problems(); }

std::optional<UnsafeCommit> find_unsafe_commit(git_repository* repo, TreeChecker& checker,
                                               const std::vector<std::pair<std::string, git_oid>>& tips,
                                               const std::vector<git_oid>& hide) {
  std::vector<git_oid> done = hide;
  for (const auto& [ref, tip] : tips) {
    git_object* obj = nullptr;
    if (git_object_lookup(&obj, repo, &tip, GIT_OBJECT_ANY) < 0) {
      return UnsafeCommit{tip, ref, {"", "it is missing"}};
    }
    // An annotated tag is followed to its commit (a merge would peel it the same way); a tree or
    // blob cannot be checked out or merged, so it is no history.
    git::Object o(obj);
    git_object* peeled = nullptr;
    if (git_object_peel(&peeled, o.get(), GIT_OBJECT_COMMIT) < 0) continue;
    git_oid start = *git_object_id(peeled);
    git_object_free(peeled);
    git_revwalk* raw = nullptr;
    git::check(git_revwalk_new(&raw, repo), "walking history");
    git::Revwalk walk(raw);
    git::check(git_revwalk_push(walk.get(), &start), "walking history");
    for (const auto& h : done) git_revwalk_hide(walk.get(), &h);  // a hidden id that is not a commit is skipped
    git_oid id;
    while (true) {
      int rc = git_revwalk_next(&id, walk.get());
      if (rc == GIT_ITEROVER) break;
      if (rc < 0) return UnsafeCommit{tip, ref, {"", "its history cannot be read (" + git::last_error_message() + ")"}};
      git_commit* c = nullptr;
      if (git_commit_lookup(&c, repo, &id) < 0) return UnsafeCommit{id, ref, {"", "it cannot be read"}};
      git_oid tree = *git_commit_tree_id(c);
      git_commit_free(c);
      if (checker.safe(tree)) continue;
      return UnsafeCommit{id, ref, checker.check(tree, 1).front()};
    }
    done.push_back(tip);
  }
  return std::nullopt;
}

std::string unsafe_path_message(const git_oid& commit, const UnsafePath& p, const std::string& where) {
  std::string what = "commit " + short_hex(commit) + (where.empty() ? "" : " " + where);
  if (p.path.empty()) return what + " cannot be checked: " + p.reason;
  return what + " has an unsafe path '" + p.path + "': " + p.reason;
}

}  // namespace skl::engine
