// Internal to runtime/: confinement of a rollout child (PYTHON-SANDBOX-NOTES.md). Kernel layers,
// in order: rlimits (address space, CPU, file size, open files, no core dumps), no new
// privileges, Landlock (read-only /usr and a few files, full access to the scratch directory
// only, no TCP bind or connect, signals and abstract Unix sockets scoped to the child) and seccomp
// (no new processes, programs or threads, no memfd or SysV IPC, no sockets, no ptrace, no io_uring, no mount or admin calls, no
// raising limits). Plain C++; Linux only.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace skl::runtime::sandbox {

struct Prepared {
  std::vector<std::uint64_t> bpf;  // the seccomp program (struct sock_filter, 8 bytes each)
  int landlock_abi = 0;            // 0: Landlock unavailable
};

// In skl-runtime, once: builds the seccomp program (libseccomp) and probes Landlock. Returns an
// error message on failure (empty on success).
std::string prepare(Prepared& out);

struct ChildLimits {
  std::uint64_t address_space_bytes = 0;  // RLIMIT_AS
  double cpu_sec = 0;                     // RLIMIT_CPU soft (SIGXCPU); hard one second later
  std::uint64_t file_size_bytes = 64ull << 20;
  int max_files = 64;
};

// In a freshly forked child: confines it. Returns an error message, empty on success; on error
// the child must not run any code. `scope_signals`: it may signal only itself (the code
// process); the simulator process must be able to stop its code process.
std::string confine(const Prepared& p, const std::string& scratch_dir, const ChildLimits& limits, bool scope_signals);

}  // namespace skl::runtime::sandbox
