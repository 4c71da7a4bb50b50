#include "runtime/protocol.h"

#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>

namespace skl::runtime::proto {

bool write_all(int fd, const char* data, size_t n, bool socket) {
  while (n > 0) {
    // On a socket, a peer that is gone is an error (EPIPE), never SIGPIPE for the whole process.
    ssize_t w = socket ? ::send(fd, data, n, MSG_NOSIGNAL) : ::write(fd, data, n);
    if (w < 0) {
      if (errno == EINTR) continue;
      return false;
    }
    data += w;
    n -= static_cast<size_t>(w);
  }
  return true;
}

namespace {
bool read_all(int fd, char* data, size_t n) {
  while (n > 0) {
    ssize_t r = ::read(fd, data, n);
    if (r < 0) {
      if (errno == EINTR) continue;
      return false;
    }
    if (r == 0) {
      errno = 0;
      return false;
    }
    data += r;
    n -= static_cast<size_t>(r);
  }
  return true;
}
}  // namespace

bool send_message(int fd, const std::string& data, bool socket) {
  if (data.size() > k_max_message) {
    errno = EMSGSIZE;
    return false;
  }
  std::uint32_t n = static_cast<std::uint32_t>(data.size());
  unsigned char len[4] = {static_cast<unsigned char>(n), static_cast<unsigned char>(n >> 8),
                          static_cast<unsigned char>(n >> 16), static_cast<unsigned char>(n >> 24)};
  return write_all(fd, reinterpret_cast<const char*>(len), 4, socket) && write_all(fd, data.data(), data.size(), socket);
}

bool recv_message(int fd, std::string& out) {
  unsigned char len[4];
  if (!read_all(fd, reinterpret_cast<char*>(len), 4)) return false;
  std::uint32_t n = len[0] | len[1] << 8 | len[2] << 16 | static_cast<std::uint32_t>(len[3]) << 24;
  if (n > k_max_message) {
    errno = EMSGSIZE;
    return false;
  }
  out.resize(n);
  return read_all(fd, out.data(), n);
}

}  // namespace skl::runtime::proto
