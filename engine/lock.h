// Internal to engine/: the writer lock. Every skl writer holds flock(LOCK_EX) on
// .git/skl/lock; the kernel drops it when the process dies, so a kill -9 never leaves it held
// (LIBGIT2-NOTES.md: crash safety).
#pragma once

#include <string>

#include "repo_format/result.h"

namespace skl::engine {

class WriterLock {
 public:
  WriterLock() = default;
  WriterLock(const WriterLock&) = delete;
  WriterLock& operator=(const WriterLock&) = delete;
  ~WriterLock();

  // Waits up to timeout_ms for the lock; a conflict error when another writer keeps it.
  Status acquire(const std::string& path, int timeout_ms);
  bool held() const { return m_fd >= 0; }

 private:
  int m_fd = -1;
};

// While holding the writer lock: removes ref and index lock files that no live writer owns
// (left by a killed process). Files younger than `min_age_ms` are kept: a plain git process may
// own them for the few milliseconds it writes a ref.
int remove_stale_git_locks(const std::string& git_dir, int min_age_ms);

}  // namespace skl::engine
