#include "runtime/sandbox.h"

#include <fcntl.h>
#include <linux/filter.h>
#include <linux/seccomp.h>
#include <sched.h>
#include <seccomp.h>
#include <sys/mman.h>
#include <sys/prctl.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstring>

namespace skl::runtime::sandbox {

namespace {

// Debian 12's linux/landlock.h knows ABI 2 only; the newer constants are defined here.
constexpr long k_sys_landlock_create_ruleset = 444, k_sys_landlock_add_rule = 445, k_sys_landlock_restrict_self = 446;
constexpr unsigned k_create_ruleset_version = 1u << 0;
constexpr int k_rule_path_beneath = 1;

constexpr std::uint64_t fs(int bit) { return 1ull << bit; }
constexpr std::uint64_t k_fs_execute = fs(0), k_fs_write_file = fs(1), k_fs_read_file = fs(2), k_fs_read_dir = fs(3);
constexpr std::uint64_t k_fs_abi1 = fs(13) - 1;  // bits 0..12
constexpr std::uint64_t k_fs_refer = fs(13), k_fs_truncate = fs(14), k_fs_ioctl_dev = fs(15);
constexpr std::uint64_t k_net_bind_tcp = 1ull << 0, k_net_connect_tcp = 1ull << 1;
constexpr std::uint64_t k_scope_abstract_unix = 1ull << 0, k_scope_signal = 1ull << 1;

struct RulesetAttr {
  std::uint64_t handled_access_fs;
  std::uint64_t handled_access_net;
  std::uint64_t scoped;
};
struct __attribute__((packed)) PathBeneathAttr {
  std::uint64_t allowed_access;
  std::int32_t parent_fd;
};

std::string errno_text(const char* what) { return std::string(what) + ": " + std::strerror(errno); }

std::uint64_t fs_rights(int abi) {
  std::uint64_t r = k_fs_abi1;
  if (abi >= 2) r |= k_fs_refer;
  if (abi >= 3) r |= k_fs_truncate;
  if (abi >= 5) r |= k_fs_ioctl_dev;
  return r;
}

std::string landlock(int abi, const std::string& scratch, bool scope_signals) {
  RulesetAttr attr{};
  attr.handled_access_fs = fs_rights(abi);
  size_t size = sizeof(std::uint64_t);
  if (abi >= 4) attr.handled_access_net = k_net_bind_tcp | k_net_connect_tcp, size = 2 * sizeof(std::uint64_t);
  if (abi >= 6) attr.scoped = k_scope_abstract_unix | (scope_signals ? k_scope_signal : 0), size = sizeof attr;
  int rs = static_cast<int>(syscall(k_sys_landlock_create_ruleset, &attr, size, 0));
  if (rs < 0) return errno_text("landlock_create_ruleset");
  const std::uint64_t read_only = k_fs_read_file | k_fs_read_dir | k_fs_execute;
  struct Rule {
    const char* path;
    std::uint64_t access;
  };
  const Rule rules[] = {{"/usr", read_only},
                        {"/etc/ld.so.cache", k_fs_read_file},
                        {"/etc/localtime", k_fs_read_file},
                        {"/proc/self", k_fs_read_file | k_fs_read_dir},
                        {"/sys/devices/system/cpu", k_fs_read_file | k_fs_read_dir},
                        {"/dev/null", k_fs_read_file | k_fs_write_file},
                        {"/dev/urandom", k_fs_read_file}};
  auto add = [&](const char* path, std::uint64_t access) -> std::string {
    int fd = ::open(path, O_PATH | O_CLOEXEC);
    if (fd < 0) return errno == ENOENT ? std::string() : errno_text(path);
    struct stat st;
    bool dir = fstat(fd, &st) == 0 && S_ISDIR(st.st_mode);
    // Directory-only rights cannot be granted on a file.
    std::uint64_t file_rights = k_fs_execute | k_fs_write_file | k_fs_read_file | (abi >= 3 ? k_fs_truncate : 0) |
                                (abi >= 5 ? k_fs_ioctl_dev : 0);
    PathBeneathAttr pb{access & (dir ? fs_rights(abi) : file_rights), fd};
    long r = syscall(k_sys_landlock_add_rule, rs, k_rule_path_beneath, &pb, 0);
    int e = errno;
    ::close(fd);
    errno = e;
    return r < 0 ? errno_text("landlock_add_rule") : std::string();
  };
  for (const Rule& r : rules)
    if (auto err = add(r.path, r.access); !err.empty()) {
      ::close(rs);
      return err;
    }
  if (auto err = add(scratch.c_str(), fs_rights(abi)); !err.empty()) {
    ::close(rs);
    return err;
  }
  if (syscall(k_sys_landlock_restrict_self, rs, 0) < 0) {
    std::string err = errno_text("landlock_restrict_self");
    ::close(rs);
    return err;
  }
  ::close(rs);
  return {};
}

}  // namespace

std::string prepare(Prepared& out) {
  long abi = syscall(k_sys_landlock_create_ruleset, nullptr, 0, k_create_ruleset_version);
  out.landlock_abi = abi < 0 ? 0 : static_cast<int>(abi);

  scmp_filter_ctx ctx = seccomp_init(SCMP_ACT_ALLOW);
  if (!ctx) return "seccomp_init failed";
  // A system call of another ABI (x32, or i386 through int 0x80) kills the whole process, not
  // only the calling thread (libseccomp's default), so the rollout ends at once and is reported.
  if (seccomp_attr_set(ctx, SCMP_FLTATR_ACT_BADARCH, SCMP_ACT_KILL_PROCESS) != 0) {
    seccomp_release(ctx);
    return "seccomp_attr_set failed";
  }
  auto deny = [&](int nr, int err = EPERM) { return seccomp_rule_add(ctx, SCMP_ACT_ERRNO(err), nr, 0); };
  int rc = 0;
  // No new processes, programs or threads: a rollout is one thread, so no limit on threads is
  // needed (5,000 threads in one rollout could take the host's PIDs). A thread gets EAGAIN, which
  // Python turns into "can't start new thread"; a process EPERM.
  for (int nr : {SCMP_SYS(fork), SCMP_SYS(vfork), SCMP_SYS(execve), SCMP_SYS(execveat)}) rc |= deny(nr);
  rc |= seccomp_rule_add(ctx, SCMP_ACT_ERRNO(EPERM), SCMP_SYS(clone), 1, SCMP_A0(SCMP_CMP_MASKED_EQ, CLONE_THREAD, 0));
  rc |= seccomp_rule_add(ctx, SCMP_ACT_ERRNO(EAGAIN), SCMP_SYS(clone), 1,
                         SCMP_A0(SCMP_CMP_MASKED_EQ, CLONE_THREAD, CLONE_THREAD));
  rc |= deny(SCMP_SYS(clone3), ENOSYS);  // EPERM would stop glibc falling back to clone
  // Memory the address-space limit does not count: memfd and SysV shared memory (which also
  // outlives the process), message queues and semaphores, POSIX queues, and pipe buffers grown
  // past their default.
  for (int nr : {SCMP_SYS(memfd_create), SCMP_SYS(memfd_secret), SCMP_SYS(shmget), SCMP_SYS(shmat), SCMP_SYS(shmdt),
                 SCMP_SYS(shmctl), SCMP_SYS(msgget), SCMP_SYS(msgsnd), SCMP_SYS(msgrcv), SCMP_SYS(msgctl),
                 SCMP_SYS(semget), SCMP_SYS(semop), SCMP_SYS(semtimedop), SCMP_SYS(semctl), SCMP_SYS(mq_open),
                 SCMP_SYS(mq_unlink), SCMP_SYS(mq_timedsend), SCMP_SYS(mq_timedreceive), SCMP_SYS(mq_notify),
                 SCMP_SYS(mq_getsetattr)})
    rc |= deny(nr);
  rc |= seccomp_rule_add(ctx, SCMP_ACT_ERRNO(EPERM), SCMP_SYS(fcntl), 1, SCMP_A1(SCMP_CMP_EQ, F_SETPIPE_SZ));
  // A rollout dies with its parent and its process group: it may not leave either.
  for (int nr : {SCMP_SYS(setsid), SCMP_SYS(setpgid)}) rc |= deny(nr);
  rc |= seccomp_rule_add(ctx, SCMP_ACT_ERRNO(EPERM), SCMP_SYS(prctl), 1, SCMP_A0(SCMP_CMP_EQ, PR_SET_PDEATHSIG));
  rc |= seccomp_rule_add(ctx, SCMP_ACT_ERRNO(EPERM), SCMP_SYS(prctl), 1, SCMP_A0(SCMP_CMP_EQ, PR_SET_CHILD_SUBREAPER));
  // No sockets at all (Landlock also denies TCP; this covers UDP and Unix sockets).
  for (int nr : {SCMP_SYS(socket), SCMP_SYS(socketpair), SCMP_SYS(connect), SCMP_SYS(bind), SCMP_SYS(listen),
                 SCMP_SYS(accept), SCMP_SYS(accept4)})
    rc |= deny(nr);
  // Other processes, kernel interfaces and administration.
  for (int nr : {SCMP_SYS(ptrace), SCMP_SYS(process_vm_readv), SCMP_SYS(process_vm_writev), SCMP_SYS(pidfd_open),
                 SCMP_SYS(pidfd_getfd), SCMP_SYS(pidfd_send_signal), SCMP_SYS(kcmp), SCMP_SYS(io_uring_setup),
                 SCMP_SYS(io_uring_enter), SCMP_SYS(io_uring_register), SCMP_SYS(mount), SCMP_SYS(umount2),
                 SCMP_SYS(pivot_root), SCMP_SYS(chroot), SCMP_SYS(unshare), SCMP_SYS(setns), SCMP_SYS(bpf),
                 SCMP_SYS(perf_event_open), SCMP_SYS(userfaultfd), SCMP_SYS(keyctl), SCMP_SYS(add_key),
                 SCMP_SYS(request_key), SCMP_SYS(init_module), SCMP_SYS(finit_module), SCMP_SYS(delete_module),
                 SCMP_SYS(kexec_load), SCMP_SYS(reboot), SCMP_SYS(swapon), SCMP_SYS(swapoff), SCMP_SYS(acct),
                 SCMP_SYS(sethostname), SCMP_SYS(setdomainname), SCMP_SYS(syslog), SCMP_SYS(quotactl),
                 SCMP_SYS(open_by_handle_at), SCMP_SYS(name_to_handle_at), SCMP_SYS(setrlimit), SCMP_SYS(mbind)})
    rc |= deny(nr);
  // File metadata, which Landlock does not cover (a chmod or utime in the repository), and
  // priorities, scheduling, identities and clocks.
  for (int nr : {SCMP_SYS(chmod), SCMP_SYS(fchmod), SCMP_SYS(fchmodat), SCMP_SYS(chown), SCMP_SYS(fchown),
                 SCMP_SYS(lchown), SCMP_SYS(fchownat), SCMP_SYS(utime), SCMP_SYS(utimes), SCMP_SYS(utimensat),
                 SCMP_SYS(futimesat), SCMP_SYS(setxattr), SCMP_SYS(lsetxattr), SCMP_SYS(fsetxattr),
                 SCMP_SYS(removexattr), SCMP_SYS(lremovexattr), SCMP_SYS(fremovexattr), SCMP_SYS(setpriority),
                 SCMP_SYS(sched_setscheduler), SCMP_SYS(sched_setparam), SCMP_SYS(sched_setattr),
                 SCMP_SYS(ioprio_set), SCMP_SYS(setuid), SCMP_SYS(setgid), SCMP_SYS(setreuid), SCMP_SYS(setregid),
                 SCMP_SYS(setresuid), SCMP_SYS(setresgid), SCMP_SYS(setgroups), SCMP_SYS(setfsuid),
                 SCMP_SYS(setfsgid), SCMP_SYS(capset), SCMP_SYS(settimeofday), SCMP_SYS(clock_settime),
                 SCMP_SYS(adjtimex), SCMP_SYS(clock_adjtime), SCMP_SYS(iopl), SCMP_SYS(ioperm), SCMP_SYS(mknod),
                 SCMP_SYS(mknodat)})
    rc |= deny(nr);
  rc |= seccomp_rule_add(ctx, SCMP_ACT_ERRNO(EPERM), 452, 0);  // fchmodat2 (Linux 6.6), unknown to libseccomp 2.5
  // prlimit64 may read limits (new_limit NULL), never set them.
  rc |= seccomp_rule_add(ctx, SCMP_ACT_ERRNO(EPERM), SCMP_SYS(prlimit64), 1, SCMP_A2(SCMP_CMP_NE, 0));
  if (rc != 0) {
    seccomp_release(ctx);
    return "seccomp_rule_add failed";
  }
  // Export the compiled program once; children load it with one prctl (no libseccomp after fork).
  int mfd = memfd_create("skl-seccomp", MFD_CLOEXEC);
  if (mfd < 0) {
    seccomp_release(ctx);
    return errno_text("memfd_create");
  }
  rc = seccomp_export_bpf(ctx, mfd);
  seccomp_release(ctx);
  if (rc != 0) {
    ::close(mfd);
    return "seccomp_export_bpf failed";
  }
  off_t size = lseek(mfd, 0, SEEK_END);
  if (size <= 0 || size % 8 != 0) {
    ::close(mfd);
    return "seccomp program has an odd size";
  }
  out.bpf.resize(static_cast<size_t>(size) / 8);
  if (pread(mfd, out.bpf.data(), static_cast<size_t>(size), 0) != size) {
    ::close(mfd);
    return errno_text("reading the seccomp program");
  }
  ::close(mfd);
  return {};
}

std::string confine(const Prepared& p, const std::string& scratch, const ChildLimits& limits, bool scope_signals) {
  auto set = [](int res, rlim_t soft, rlim_t hard) { rlimit r{soft, hard}; return setrlimit(res, &r) == 0; };
  if (limits.address_space_bytes && !set(RLIMIT_AS, limits.address_space_bytes, limits.address_space_bytes))
    return errno_text("setrlimit(RLIMIT_AS)");
  if (limits.cpu_sec > 0) {
    rlim_t soft = static_cast<rlim_t>(std::ceil(limits.cpu_sec));
    if (!set(RLIMIT_CPU, soft, soft + 1)) return errno_text("setrlimit(RLIMIT_CPU)");
  }
  if (!set(RLIMIT_FSIZE, limits.file_size_bytes, limits.file_size_bytes)) return errno_text("setrlimit(RLIMIT_FSIZE)");
  if (!set(RLIMIT_NOFILE, static_cast<rlim_t>(limits.max_files), static_cast<rlim_t>(limits.max_files)))
    return errno_text("setrlimit(RLIMIT_NOFILE)");
  if (!set(RLIMIT_CORE, 0, 0)) return errno_text("setrlimit(RLIMIT_CORE)");
  // No capabilities (skl may run as root): drop the bounding set, then clear the process's sets.
  for (int cap = 0; cap <= 63; ++cap)
    if (prctl(PR_CAPBSET_DROP, cap, 0, 0, 0) != 0 && errno != EINVAL) return errno_text("PR_CAPBSET_DROP");
  struct {
    std::uint32_t version;
    int pid;
  } cap_header{0x20080522 /* _LINUX_CAPABILITY_VERSION_3 */, 0};
  struct {
    std::uint32_t effective, permitted, inheritable;
  } cap_data[2] = {};
  if (syscall(SYS_capset, &cap_header, cap_data) != 0) return errno_text("capset");
  if (prctl(PR_SET_NO_NEW_PRIVS, 1, 0, 0, 0) != 0) return errno_text("PR_SET_NO_NEW_PRIVS");
  if (p.landlock_abi < 1) return "the kernel has no Landlock";
  if (auto err = landlock(p.landlock_abi, scratch, scope_signals); !err.empty()) return err;
  sock_fprog prog{static_cast<unsigned short>(p.bpf.size()),
                  reinterpret_cast<sock_filter*>(const_cast<std::uint64_t*>(p.bpf.data()))};
  if (prctl(PR_SET_SECCOMP, SECCOMP_MODE_FILTER, &prog, 0, 0) != 0) return errno_text("PR_SET_SECCOMP");
  return {};
}

}  // namespace skl::runtime::sandbox
