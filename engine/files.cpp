#include "engine/files.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>

namespace skl::engine {

Result<std::string> read_untrusted_file(const std::string& path, size_t max_bytes, const std::string& what) {
  int fd = ::open(path.c_str(), O_RDONLY | O_NOFOLLOW | O_CLOEXEC | O_NONBLOCK);
  if (fd < 0)
    return Error::invalid("cannot read " + path + ": " + (errno == ELOOP ? std::string("it is a symbolic link") : std::strerror(errno)));
  struct stat st {};
  if (::fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
    ::close(fd);
    return Error::invalid("cannot read " + path + ": not a regular file");
  }
  std::string out;
  char buf[1 << 16];
  for (;;) {
    ssize_t n = ::read(fd, buf, sizeof buf);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) {
      int e = errno;
      ::close(fd);
      return Error::invalid("cannot read " + path + ": " + std::strerror(e));
    }
    if (n == 0) break;
    out.append(buf, static_cast<size_t>(n));
    if (out.size() > max_bytes) {
      ::close(fd);
      return Error::invalid(path + " is larger than " + what);
    }
  }
  ::close(fd);
  return out;
}

Status write_file_atomic(const std::string& path, const std::string& bytes) {
  std::string tmp = path + ".tmp";
  {
    std::ofstream f(tmp, std::ios::binary | std::ios::trunc);
    f << bytes;
    if (!f.flush()) return Error::environment("cannot write " + path);
  }
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) return Error::environment("cannot write " + path + ": " + ec.message());
  return ok();
}

void ensure_skl_dir(const std::string& workdir) {
  std::error_code ec;
  std::filesystem::create_directories(workdir + ".skl", ec);
  if (!std::filesystem::exists(workdir + ".skl/.gitignore", ec)) std::ofstream(workdir + ".skl/.gitignore") << "*\n";
}

}  // namespace skl::engine
