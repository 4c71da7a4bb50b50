// Internal to runtime/: messages between skl and skl-runtime, and between skl-runtime and its
// rollout children. A message is a 4-byte little-endian length and that many bytes of JSON.
#pragma once

#include <cstdint>
#include <string>

namespace skl::runtime::proto {

constexpr std::uint32_t k_max_message = 512u << 20;  // a rollout's trajectory can be large

// Writes all of `data` as one message; false on error (errno set). `socket`: fd is a socket and
// a vanished peer is EPIPE rather than SIGPIPE (skl's side; the sandboxed children write pipes
// and may not call send(2)).
bool send_message(int fd, const std::string& data, bool socket = false);
// Reads one message; false on EOF or error (errno 0 on a clean EOF).
bool recv_message(int fd, std::string& out);
// write(2) (send(2) with MSG_NOSIGNAL when `socket`) until done, retrying on EINTR.
bool write_all(int fd, const char* data, size_t n, bool socket = false);

}  // namespace skl::runtime::proto
