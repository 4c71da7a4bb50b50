// Internal to runtime/: messages between skl and skl-runtime, and between skl-runtime and its
// rollout children. A message is a 4-byte little-endian length and that many bytes of JSON.
#pragma once

#include <cstdint>
#include <string>

namespace skl::runtime::proto {

constexpr std::uint32_t k_max_message = 512u << 20;  // a rollout's trajectory can be large

// Writes all of `data` as one message; false on error (errno set).
bool send_message(int fd, const std::string& data);
// Reads one message; false on EOF or error (errno 0 on a clean EOF).
bool recv_message(int fd, std::string& out);
// write(2) until done, retrying on EINTR.
bool write_all(int fd, const char* data, size_t n);

}  // namespace skl::runtime::proto
