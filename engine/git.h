// Internal to engine/: RAII for libgit2 handles and the one place libgit2 errors are read
// (CONVENTIONS: every libgit2 call goes through check(rc)). Not included by public headers.
#pragma once

#include <git2.h>

#include <memory>
#include <optional>
#include <string>
#include <string_view>

#include "repo_format/result.h"

namespace skl::engine::git {

template <typename T, void (*F)(T*)>
struct Deleter {
  void operator()(T* p) const { if (p) F(p); }
};
template <typename T, void (*F)(T*)>
using Handle = std::unique_ptr<T, Deleter<T, F>>;

using Repository = Handle<git_repository, git_repository_free>;
using Commit = Handle<git_commit, git_commit_free>;
using Tree = Handle<git_tree, git_tree_free>;
using TreeEntry = Handle<git_tree_entry, git_tree_entry_free>;
using Blob = Handle<git_blob, git_blob_free>;
using Reference = Handle<git_reference, git_reference_free>;
using Revwalk = Handle<git_revwalk, git_revwalk_free>;
using Signature = Handle<git_signature, git_signature_free>;
using Object = Handle<git_object, git_object_free>;
using Index = Handle<git_index, git_index_free>;
using Remote = Handle<git_remote, git_remote_free>;
using Config = Handle<git_config, git_config_free>;
using Patch = Handle<git_patch, git_patch_free>;
using ReferenceIterator = Handle<git_reference_iterator, git_reference_iterator_free>;
using Odb = Handle<git_odb, git_odb_free>;

// Message of the last libgit2 error, read at once.
std::string last_error_message();

// Throws Fatal with the libgit2 message when rc < 0: for calls that fail only when the machine or
// the repository is broken. Calls that can fail for a user's reason check rc themselves first.
void check(int rc, std::string_view what);
// Same, but returns an Error value of the given kind instead of throwing.
Error error_from(int rc, ErrorKind kind, std::string_view what);

std::string hex(const git_oid& oid);
std::optional<git_oid> parse_oid(std::string_view hex);

// The blob at `path` in `tree`, or nullopt when there is none (or it is not a blob).
std::optional<std::string> read_blob_at(git_repository* repo, const git_tree* tree, std::string_view path);
std::optional<git_oid> blob_id_at(const git_tree* tree, std::string_view path);
std::optional<git_oid> subtree_id(const git_tree* tree, std::string_view name);
std::string read_blob(git_repository* repo, const git_oid& id);

Commit lookup_commit(git_repository* repo, const git_oid& id);
Tree commit_tree(const git_commit* c);
Tree lookup_tree(git_repository* repo, const git_oid& id);

// Process-wide libgit2 initialisation (idempotent).
void ensure_initialised();

}  // namespace skl::engine::git
