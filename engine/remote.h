// Sharing (SPEC §3 `skl clone | remote | fetch | pull | push`) through libgit2, for local paths,
// file://, git://, http(s):// and ssh://. Plain data in and out: the CLI fills RemoteOptions
// (progress callbacks, where the ssh keys and known_hosts are) and prints the results.
// Every ref these operations move goes through the write path, so `skl op log` shows it and
// `skl undo` can reverse it (the remote itself is never changed by undo).
// The test results `skl test --record` keeps in refs/notes/skl-tests travel with the branches:
// fetched into refs/notes/remotes/<remote>/skl-tests, and moved here and on the remote only by
// fast-forward; diverged notes are kept apart and reported as a warning, never forced.
#pragma once

#include <cstddef>
#include <functional>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "engine/merge.h"
#include "engine/repo.h"

namespace skl::engine {

// Objects coming in (clone, fetch, pull).
struct TransferProgress {
  size_t total_objects = 0;
  size_t received_objects = 0;
  size_t indexed_objects = 0;
  size_t received_bytes = 0;
};

// Objects going out (push).
struct PushProgress {
  size_t current = 0;
  size_t total = 0;
  size_t bytes = 0;
};

// Optional progress reports, called on the calling thread while a transfer runs. Empty functions
// are not called.
struct RemoteCallbacks {
  std::function<void(const TransferProgress&)> on_transfer;
  std::function<void(const PushProgress&)> on_push_transfer;
  // Text the server sends for the user (hook output, "Counting objects …"); may hold partial
  // lines and carriage returns, as it arrived.
  std::function<void(std::string_view)> on_server_message;
};

// How to authenticate over ssh:// and check the server's host key. The CLI fills it from $HOME
// and SSH_AUTH_SOCK; the engine reads no environment.
struct SshSettings {
  bool use_agent = false;               // try the keys of a running ssh-agent first
  std::vector<std::string> key_files;   // private keys to try, in order (".pub" next to each, if any)
  std::string known_hosts;              // path of a known_hosts file; plain entries only (hashed ones are skipped)
  std::string default_user = "git";     // when the URL names no user (ssh uses the local login name)
};

struct RemoteOptions {
  RemoteCallbacks callbacks;
  SshSettings ssh;
};

struct RemoteInfo {
  std::string name;
  std::string url;
  std::string push_url;  // empty = same as url
};

// A ref that changed here (remote-tracking refs after fetch, the branch after push).
struct RefUpdate {
  std::string ref;        // "refs/remotes/origin/main"
  std::string remote_ref; // the remote's name for it: "refs/heads/main"
  std::string before;     // hex; empty = did not exist
  std::string after;      // hex; empty = deleted
};

// ---- remotes ----------------------------------------------------------------------------------

Result<std::vector<RemoteInfo>> list_remotes(Repo& repo);
Result<RemoteInfo> add_remote(Repo& repo, const std::string& name, const std::string& url);
// Removes the remote, its remote-tracking refs (as one recorded operation) and the upstream
// settings of branches that pointed at it.
Status remove_remote(Repo& repo, const std::string& name);
// The remote `push`, `fetch` and `pull` use when none is named: the current branch's upstream
// remote, else "origin". A not_found error when there is no such remote.
Result<std::string> default_remote(Repo& repo);

// The directory `git clone URL` would create: the last path component without ".git".
std::string default_clone_dir(const std::string& url);

// ---- transfers --------------------------------------------------------------------------------

struct CloneResult {
  std::string dir;       // absolute, with a trailing '/'
  std::string url;
  std::string branch;    // checked-out branch ("main")
  std::string head;      // its commit (hex)
  size_t objects = 0;    // objects received
  std::string notes;     // the test results copied into refs/notes/skl-tests (hex); empty = none
  std::vector<Warning> warnings;  // for the CLI to print (the index could not be built …)
};
// Clones URL into DIR (which must not exist or be empty), checks that the result is a skl
// repository (skl.json at HEAD; otherwise the directory is removed and an invalid error is
// returned), copies the remote's test results (refs/notes/skl-tests, also as
// refs/notes/remotes/origin/skl-tests) and records the first operation ("clone"). Test results
// that cannot be fetched are a warning, not an error.
Result<CloneResult> clone(const std::string& url, const std::string& dir, const OpContext& ctx,
                          const RemoteOptions& options);

struct FetchResult {
  std::string remote;
  std::string url;
  std::vector<RefUpdate> updated;  // remote-tracking refs that moved (sorted by ref), the notes' one included
  size_t objects = 0;              // objects received
  std::optional<RefUpdate> notes;  // refs/notes/skl-tests created or fast-forwarded to the remote's
};
// Updates refs/remotes/<remote>/* from the remote's branches and, when the remote has test results,
// refs/notes/remotes/<remote>/skl-tests from its refs/notes/skl-tests; refs/notes/skl-tests follows
// when that is a fast-forward (or it does not exist), else a warning says how to combine them. One
// recorded operation "fetch". `remote` empty = default_remote().
Result<FetchResult> fetch(Repo& repo, const std::string& remote, const RemoteOptions& options);

struct PullResult {
  FetchResult fetch;
  std::string merged_ref;  // "refs/remotes/origin/main"
  MergeResult merge;       // conflicts stop the merge as `skl merge` does (outcome conflicts)
};
// fetch, then merges the remote's `branch` (empty = the current branch's upstream, else the same
// name) into the current branch: fast-forward or merge commit.
Result<PullResult> pull(Repo& repo, const std::string& remote, const std::string& branch,
                        const std::string& message, const RemoteOptions& options);

struct PushResult {
  std::string remote;
  std::string url;
  std::string branch;        // local branch pushed ("main")
  std::string remote_ref;    // "refs/heads/main" on the remote
  std::string before;        // the remote's value before (hex; empty = new branch there)
  std::string after;         // what it holds now
  bool up_to_date = false;   // the branch was already there (test results may still have been sent)
  bool upstream_set = false; // branch.<branch>.remote/merge were written
  // refs/notes/skl-tests, when it exists here. `pushed` only for a fast-forward (or a new ref
  // there); otherwise a warning on the repo says why not and how to reconcile.
  struct Notes {
    std::string before;      // the remote's value before (hex; empty = none there)
    std::string after;       // what it holds now
    bool pushed = false;
  };
  std::optional<Notes> notes;
};
// Pushes `branch` (empty = the current one) to the same name on `remote` (empty =
// default_remote()). A non-fast-forward is refused (conflict, hint "run 'skl pull' first"); a
// server that refuses the update (a hook) gives a failed error "the remote rejected REF: STATUS".
// With set_upstream the branch tracks the remote branch afterwards. refs/notes/skl-tests goes along
// when it is a fast-forward of the remote's; when not (or the server refuses it) the branch is
// still pushed and a warning says the test results were not.
Result<PushResult> push(Repo& repo, const std::string& remote, const std::string& branch, bool set_upstream,
                        const RemoteOptions& options);

}  // namespace skl::engine
