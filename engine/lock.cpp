#include "engine/lock.h"

#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstring>
#include <filesystem>
#include <thread>

namespace skl::engine {

WriterLock::~WriterLock() {
  if (m_fd >= 0) {
    flock(m_fd, LOCK_UN);
    close(m_fd);
  }
}

Status WriterLock::acquire(const std::string& path, int timeout_ms) {
  int fd = open(path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (fd < 0) return Error::environment("cannot open the lock file '" + path + "': " + std::strerror(errno));
  auto deadline = std::chrono::steady_clock::now() + std::chrono::milliseconds(timeout_ms);
  int delay_ms = 1;
  while (flock(fd, LOCK_EX | LOCK_NB) != 0) {
    if (errno != EWOULDBLOCK && errno != EINTR) {
      int e = errno;
      close(fd);
      return Error::environment("cannot lock '" + path + "': " + std::strerror(e));
    }
    if (std::chrono::steady_clock::now() >= deadline) {
      close(fd);
      return Error::conflict("another skl process is writing to this repository (waited " +
                                 std::to_string(timeout_ms / 1000) + " s for " + path + ")",
                             "retry when it has finished");
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(delay_ms));
    delay_ms = std::min(delay_ms * 2, 20);
  }
  m_fd = fd;
  return ok();
}

int remove_stale_git_locks(const std::string& git_dir, int min_age_ms) {
  namespace fs = std::filesystem;
  int removed = 0;
  auto now = fs::file_time_type::clock::now();
  auto consider = [&](const fs::path& p) {
    std::error_code ec;
    auto mtime = fs::last_write_time(p, ec);
    if (ec) return;
    if (now - mtime < std::chrono::milliseconds(min_age_ms)) return;
    if (fs::remove(p, ec)) ++removed;
  };
  std::error_code ec;
  for (const char* name : {"packed-refs.lock", "HEAD.lock", "index.lock", "config.lock"}) {
    fs::path p = fs::path(git_dir) / name;
    if (fs::exists(p, ec)) consider(p);
  }
  fs::path refs = fs::path(git_dir) / "refs";
  if (fs::exists(refs, ec)) {
    for (auto it = fs::recursive_directory_iterator(refs, fs::directory_options::skip_permission_denied, ec);
         !ec && it != fs::recursive_directory_iterator(); it.increment(ec)) {
      if (it->is_regular_file(ec) && it->path().extension() == ".lock") consider(it->path());
    }
  }
  return removed;
}

}  // namespace skl::engine
