#include "engine/git.h"

#include <cstring>
#include <mutex>

namespace skl::engine::git {

std::string last_error_message() {
  const git_error* e = git_error_last();
  return e && e->message ? std::string(e->message) : std::string("unknown libgit2 error");
}

void check(int rc, std::string_view what) {
  if (rc >= 0) return;
  throw Fatal(std::string(what) + ": " + last_error_message());
}

Error error_from(int rc, ErrorKind kind, std::string_view what) {
  std::string msg = rc < 0 ? last_error_message() : std::string("failed");
  return Error{kind, std::string(what) + ": " + msg, {}};
}

std::string hex(const git_oid& oid) {
  char buf[GIT_OID_HEXSZ + 1];
  git_oid_tostr(buf, sizeof buf, &oid);
  return buf;
}

std::optional<git_oid> parse_oid(std::string_view h) {
  if (h.size() != GIT_OID_HEXSZ) return std::nullopt;
  git_oid oid;
  if (git_oid_fromstrn(&oid, h.data(), h.size()) < 0) return std::nullopt;
  return oid;
}

std::optional<git_oid> blob_id_at(const git_tree* tree, std::string_view path) {
  git_tree_entry* raw = nullptr;
  std::string p(path);
  if (git_tree_entry_bypath(&raw, tree, p.c_str()) < 0) return std::nullopt;
  TreeEntry e(raw);
  if (git_tree_entry_type(e.get()) != GIT_OBJECT_BLOB) return std::nullopt;
  return *git_tree_entry_id(e.get());
}

std::optional<git_oid> subtree_id(const git_tree* tree, std::string_view name) {
  std::string n(name);
  const git_tree_entry* e = git_tree_entry_byname(tree, n.c_str());
  if (!e || git_tree_entry_type(e) != GIT_OBJECT_TREE) return std::nullopt;
  return *git_tree_entry_id(e);
}

std::string read_blob(git_repository* repo, const git_oid& id) {
  git_blob* raw = nullptr;
  check(git_blob_lookup(&raw, repo, &id), "reading blob " + hex(id));
  Blob b(raw);
  return std::string(static_cast<const char*>(git_blob_rawcontent(b.get())), git_blob_rawsize(b.get()));
}

std::optional<std::string> read_blob_at(git_repository* repo, const git_tree* tree, std::string_view path) {
  auto id = blob_id_at(tree, path);
  if (!id) return std::nullopt;
  return read_blob(repo, *id);
}

Commit lookup_commit(git_repository* repo, const git_oid& id) {
  git_commit* raw = nullptr;
  check(git_commit_lookup(&raw, repo, &id), "reading commit " + hex(id));
  return Commit(raw);
}

Tree commit_tree(const git_commit* c) {
  git_tree* raw = nullptr;
  check(git_commit_tree(&raw, c), "reading the tree of commit " + hex(*git_commit_id(c)));
  return Tree(raw);
}

Tree lookup_tree(git_repository* repo, const git_oid& id) {
  git_tree* raw = nullptr;
  check(git_tree_lookup(&raw, repo, &id), "reading tree " + hex(id));
  return Tree(raw);
}

void ensure_initialised() {
  static std::once_flag once;
  std::call_once(once, [] { git_libgit2_init(); });
}

}  // namespace skl::engine::git
