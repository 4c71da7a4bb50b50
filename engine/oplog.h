// The operation log (SPEC §3 `skl op log`, `skl undo`, `skl redo`): every operation that moved a
// ref is a commit on refs/skl/ops whose tree holds op.json with the refs before and after. Undo
// restores the refs of the most recent operation not yet undone, as a new operation; redo
// re-applies the most recently undone one. History itself is never rewritten.
#pragma once

#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "engine/repo.h"

namespace skl::engine {

struct RefChange {
  std::string ref;
  std::string before;  // hex, empty = did not exist
  std::string after;
};

struct OpRecord {
  std::string id;  // commit of the op record on refs/skl/ops
  std::string kind;         // the command's kind: edit, merge, undo, redo, reconcile …
  std::string description;  // "edit move_block"
  std::string command;      // command line
  std::string user;
  int64_t time = 0;                // seconds since the epoch
  std::string target;              // for undo/redo: the op undone or redone
  std::vector<RefChange> changes;  // refs that differ between before and after
  std::string head_before, head_after;
};

// Newest first; at most `limit` (0 = all).
Result<std::vector<OpRecord>> op_log(Repo& repo, size_t limit);

struct UndoResult {
  OpRecord undone;  // the operation whose effect was reversed (or re-applied, for redo)
  std::vector<RefChange> changes;  // what this undo/redo did to the refs
  std::string session_reopened;    // undo_reopening / redo_reopening: the session made current again
};
// `expected_op`: the id of the operation the caller means to undo (a page that showed it); when
// another is the last one by the time the writer lock is held, a conflict and nothing changes.
Result<UndoResult> undo(Repo& repo, const std::string& expected_op = "");
Result<UndoResult> redo(Repo& repo);
// The operation undo would reverse now (none: nothing to undo).
Result<std::optional<OpRecord>> undo_target(Repo& repo);

}  // namespace skl::engine
