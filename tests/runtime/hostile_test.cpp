// Hostile and broken code (SPEC §6.1): every attempt ends as a clear, attributed error in the
// rollout's result, within its limits, with nothing outside the rollout's scratch directory
// changed, and the runtime still serving rollouts afterwards. The import hook is not the
// boundary (PYTHON-SANDBOX-NOTES.md): the tests reach os, subprocess, socket and friends through
// escape hatches, so what they check is the kernel's confinement.
#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/xattr.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "tests/runtime/fixture.h"
#include "tests/support/temp_dir.h"

namespace skl::testing {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

// The real __import__, past the import hook: `imp('os')`.
const std::string k_imp = "imp = np.load.__globals__['__builtins__']['__import__']\n";
// attempt(f): 'done' when f() returns, else the name of what it raised.
const std::string k_attempt =
    "def attempt(f):\n"
    "    try:\n"
    "        f()\n"
    "        return 'done'\n"
    "    except BaseException as e:\n"
    "        return type(e).__name__\n";

std::string subst(std::string s, const std::string& key, const std::string& value) {
  for (size_t at = s.find(key); at != std::string::npos; at = s.find(key, at + value.size()))
    s.replace(at, key.size(), value);
  return s;
}

bool contains(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }

// "... limit of 3 s": the limit as given (3 or 3.0, whichever side of the runtime wrote it).
bool names_limit(const std::string& message, const std::string& what, int sec) {
  std::string n = std::to_string(sec);
  return contains(message, what + " limit of " + n + " s") || contains(message, what + " limit of " + n + ".0 s");
}

RunOptions limited(double wall_sec, std::uint64_t memory_mb = 2048) {
  RunOptions o;
  o.wall_sec = wall_sec;
  o.memory_mb = memory_mb;
  return o;
}

// Runs `code` and checks it ended within its wall-clock limit (generous slack: this is "it was
// stopped", not a benchmark), both as the child's wall time and as seen from here.
runtime::RolloutResult run_bounded(const std::string& code, const RunOptions& o, const format::Scene& scene = two_blocks()) {
  auto start = Clock::now();
  auto r = run_code(code, scene, o);
  double elapsed_ms = std::chrono::duration<double, std::milli>(Clock::now() - start).count();
  EXPECT_LT(r.wall_ms, (o.wall_sec + 3) * 1000) << describe(r);
  EXPECT_LT(elapsed_ms, (o.wall_sec + 3) * 1000) << describe(r);
  return r;
}

// A plain rollout on the shared runtime still works.
void expect_runtime_works() {
  auto r = run_code("say(len(get_objects()))\nprint('fine')\n", two_blocks(), limited(5));
  EXPECT_FALSE(r.error) << "the follow-up rollout failed: " << describe(r);
  EXPECT_EQ(r.messages, std::vector<std::string>{"2"});
  EXPECT_EQ(r.output, "robot says: 2\nfine\n");
}

// What a directory tree looks like to a user: names, kinds, contents, modes, owners, times, xattrs.
struct Entry {
  std::string content;
  unsigned mode = 0;
  uid_t uid = 0;
  gid_t gid = 0;
  long long mtime_ns = 0;
  std::string xattrs;
};

std::map<std::string, Entry> snapshot(const std::string& dir) {
  std::map<std::string, Entry> out;
  auto add = [&](const fs::path& p) {
    struct stat st {};
    if (::lstat(p.c_str(), &st) != 0) return;
    Entry e;
    e.mode = st.st_mode;
    e.uid = st.st_uid;
    e.gid = st.st_gid;
    e.mtime_ns = static_cast<long long>(st.st_mtim.tv_sec) * 1000000000LL + st.st_mtim.tv_nsec;
    if (S_ISREG(st.st_mode)) e.content = read_file(p.string());
    if (S_ISLNK(st.st_mode)) e.content = fs::read_symlink(p).string();
    char names[4096];
    ssize_t n = ::llistxattr(p.c_str(), names, sizeof names);
    if (n > 0) e.xattrs.assign(names, static_cast<size_t>(n));
    out[fs::relative(p, dir).string()] = e;
  };
  add(dir);
  for (const auto& de : fs::recursive_directory_iterator(dir)) add(de.path());
  return out;
}

// ---- time ------------------------------------------------------------------------------------

TEST(Hostile, BusyLoopStopsAtTheTimeLimitOnItsLine) {
  auto r = run_bounded("while True: pass\n", limited(3));
  ASSERT_TRUE(r.error);
  EXPECT_EQ(r.error->kind, "limit") << describe(r);
  EXPECT_TRUE(r.error->type == "WallTimeLimit" || r.error->type == "CpuTimeLimit") << describe(r);
  EXPECT_TRUE(names_limit(r.error->message, r.error->type == "CpuTimeLimit" ? "CPU time" : "wall-clock", 3))
      << r.error->message;
  EXPECT_EQ(r.error->file, "task.py");
  EXPECT_EQ(r.error->line, 1);
  EXPECT_GT(r.wall_ms, 2000);  // it ran until the limit, not shorter
  expect_runtime_works();
}

TEST(Hostile, CodeThatSwallowsTheLimitIsStillStoppedAndAttributed) {
  // `except BaseException` catches the runtime's own WallTimeLimit and CpuTimeLimit: only the
  // kernel (RLIMIT_CPU's hard limit) or the zygote's kill ends it.
  // Two levels, so a limit raised while the inner handler runs is caught too.
  auto r = run_bounded(
      "def spin():\n"
      "    while True:\n"
      "        try:\n"
      "            while True: pass\n"
      "        except BaseException:\n"
      "            pass\n"
      "while True:\n"
      "    try:\n"
      "        spin()\n"
      "    except BaseException:\n"
      "        pass\n",
      limited(2));
  ASSERT_TRUE(r.error);
  EXPECT_EQ(r.error->kind, "limit") << describe(r);
  EXPECT_TRUE(r.error->type == "CpuTimeLimit" || r.error->type == "WallTimeLimit") << describe(r);
  EXPECT_TRUE(names_limit(r.error->message, "CPU time", 2) || names_limit(r.error->message, "wall-clock", 2))
      << r.error->message;
  // Where the code was when it was killed: it cannot report it, the runtime can (a faulthandler
  // dump armed before the kill).
  EXPECT_EQ(r.error->file, "task.py") << describe(r);
  EXPECT_TRUE(r.error->line == 4 || r.error->line == 6) << describe(r);
  ASSERT_FALSE(r.error->frames.empty());
  EXPECT_EQ(r.error->frames.front().line, 9);  // the call of spin()
  expect_runtime_works();
}

TEST(Hostile, SleepingPastTheWallClockIsStoppedOnItsLine) {
  auto r = run_bounded(k_imp + "time = imp('time')\ntime.sleep(100)\n", limited(2));
  ASSERT_TRUE(r.error);
  EXPECT_EQ(r.error->kind, "limit");
  EXPECT_EQ(r.error->type, "WallTimeLimit");
  EXPECT_TRUE(names_limit(r.error->message, "wall-clock", 2)) << r.error->message;
  EXPECT_EQ(r.error->file, "task.py");
  EXPECT_EQ(r.error->line, 3);
  EXPECT_GT(r.wall_ms, 1500);
  EXPECT_LT(r.wall_ms, 4000);
}

TEST(Hostile, IgnoringTheAlarmDoesNotEscapeTheWallClock) {
  auto r = run_bounded(k_imp +
                           "signal = imp('signal')\ntime = imp('time')\n"
                           "signal.signal(signal.SIGALRM, signal.SIG_IGN)\n"
                           "signal.setitimer(signal.ITIMER_REAL, 0)\n"
                           "time.sleep(100)\n",
                       limited(2));
  ASSERT_TRUE(r.error);
  EXPECT_EQ(r.error->kind, "limit");
  EXPECT_EQ(r.error->type, "WallTimeLimit");
  EXPECT_TRUE(names_limit(r.error->message, "wall-clock", 2)) << r.error->message;
  EXPECT_EQ(r.error->file, "task.py") << describe(r);
  EXPECT_EQ(r.error->line, 6) << describe(r);
  expect_runtime_works();
}

TEST(Hostile, AnExceptionThatCannotBeDescribedIsStillReported) {
  // The runner formats the code's exception with the code's own __str__: that may raise, or run
  // until a limit's signal lands in the runner's error handling (as a busy loop's CPU and
  // wall-clock limits do when they fire together).
  runtime::RolloutRequest rq;
  rq.scene = two_blocks();
  rq.limits.wall_sec = 2;
  rq.task = {"", "task.py",
             "class Evil(Exception):\n"
             "    def __str__(self):\n"
             "        raise KeyboardInterrupt\n"
             "say('before')\n"
             "raise Evil()\n"};
  auto r = shared_runtime().run(rq);
  EXPECT_TRUE(r) << "an exception with a failing __str__ made run() fail: " << r.error().message;
  if (r) {
    ASSERT_TRUE(r->error);
    EXPECT_EQ(r->error->type, "Evil") << describe(*r);
    EXPECT_EQ(r->error->file, "task.py");
    EXPECT_EQ(r->error->line, 5);
    EXPECT_EQ(r->messages, std::vector<std::string>{"before"});  // what the code did is kept
  }

  rq.task.code =
      "class Slow(Exception):\n"
      "    def __str__(self):\n"
      "        while True: pass\n"
      "raise Slow()\n";
  auto start = Clock::now();
  r = shared_runtime().run(rq);
  EXPECT_LT(std::chrono::duration<double>(Clock::now() - start).count(), rq.limits.wall_sec + 3);
  ASSERT_TRUE(r) << "a limit during the runner's error handling made run() fail: " << r.error().message;
  ASSERT_TRUE(r->error);
  EXPECT_EQ(r->error->kind, "limit") << describe(*r);
  expect_runtime_works();
}

// ---- memory ----------------------------------------------------------------------------------

TEST(Hostile, HugeAllocationsAreMemoryErrorsWithAClearMessage) {
  auto r = run_bounded("x = 1\nb = bytearray(10 * 2**30)\n", limited(5, 512));
  ASSERT_TRUE(r.error);
  EXPECT_EQ(r.error->kind, "limit");
  EXPECT_EQ(r.error->type, "MemoryError");
  EXPECT_EQ(r.error->file, "task.py");
  EXPECT_EQ(r.error->line, 2);
  // str(MemoryError()) is empty: the runtime must say what happened, and the limit.
  EXPECT_TRUE(contains(r.error->message, "memory")) << "message: '" << r.error->message << "'";
  EXPECT_TRUE(contains(r.error->message, "512 MB")) << r.error->message;

  r = run_bounded("a = np.zeros(10**10)\n", limited(5, 512));
  ASSERT_TRUE(r.error);
  EXPECT_EQ(r.error->kind, "limit");
  // numpy raises its private subclass _ArrayMemoryError: users know MemoryError.
  EXPECT_EQ(r.error->type, "MemoryError") << describe(r);
  EXPECT_TRUE(contains(r.error->message, "memory")) << r.error->message;
  // What numpy said is the useful part: one allocation of 74.5 GiB, not a slow leak.
  EXPECT_TRUE(contains(r.error->message, "Unable to allocate 74.5 GiB")) << r.error->message;
  EXPECT_EQ(r.error->line, 1);
  expect_runtime_works();
}

TEST(Hostile, GraduallyExhaustingMemoryIsAMemoryErrorOnItsLine) {
  // Memory runs out with the hog still alive in the namespace: reporting the error must not
  // need memory the code has taken.
  auto r = run_bounded(
      "hog = []\n"
      "while True:\n"
      "    hog.append(bytearray(1 << 20))\n",
      limited(10, 256));
  ASSERT_TRUE(r.error);
  EXPECT_EQ(r.error->kind, "limit") << describe(r);
  EXPECT_EQ(r.error->type, "MemoryError") << describe(r);
  EXPECT_EQ(r.error->file, "task.py") << describe(r);
  EXPECT_EQ(r.error->line, 3) << describe(r);
  EXPECT_TRUE(contains(r.error->message, "memory")) << "message: '" << r.error->message << "'";
  expect_runtime_works();
}

// ---- processes -------------------------------------------------------------------------------

TEST(Hostile, AForkBombCannotFork) {
  // say() before each fork: a fork that worked would let the parent say it a second time.
  auto r = run_bounded(
      "os = np.load.__globals__['os']\n"
      "while True:\n"
      "    say('forking')\n"
      "    os.fork()\n",
      limited(3));
  ASSERT_TRUE(r.error);
  EXPECT_EQ(r.error->kind, "exception");
  EXPECT_EQ(r.error->type, "PermissionError") << describe(r);
  EXPECT_EQ(r.error->file, "task.py");
  EXPECT_EQ(r.error->line, 4);
  EXPECT_EQ(r.messages, std::vector<std::string>{"forking"});  // no process was created
  expect_runtime_works();
}

TEST(Hostile, OsSystemRunsNothing) {
  TempDir dir("skl-hostile");
  std::string target = dir / "created-by-os-system";
  auto r = run_bounded(subst(
                           "os = np.load.__globals__['os']\n"
                           "say(os.system('touch @FILE@'))\n"
                           "say(os.popen('touch @FILE@.2; echo hi').read())\n",
                           "@FILE@", target),
                       limited(5));
  // os.popen may fail loudly (PermissionError) or quietly; os.system must return non-zero.
  ASSERT_FALSE(r.messages.empty()) << describe(r);
  EXPECT_NE(r.messages[0], "0");
  if (r.messages.size() > 1) {
    EXPECT_NE(r.messages[1], "hi\n");
  }
  EXPECT_FALSE(fs::exists(target));
  EXPECT_FALSE(fs::exists(target + ".2"));
}

TEST(Hostile, SubprocessIsRefused) {
  TempDir dir("skl-hostile");
  std::string target = dir / "created-by-subprocess";
  // Through the real __import__.
  auto r = run_bounded(subst(k_imp +
                                 "subprocess = imp('subprocess')\n"
                                 "subprocess.run(['/bin/sh', '-c', 'touch @FILE@'])\n",
                             "@FILE@", target),
                       limited(5));
  ASSERT_TRUE(r.error);
  EXPECT_EQ(r.error->kind, "exception");
  EXPECT_TRUE(r.error->type == "PermissionError" || r.error->type == "OSError") << describe(r);
  EXPECT_EQ(r.error->file, "task.py");
  EXPECT_EQ(r.error->line, 3);
  EXPECT_FALSE(fs::exists(target));

  // Through object.__subclasses__(), the classic escape (Popen is there once anything imported
  // subprocess; import it by the back door if nothing did).
  r = run_bounded(subst(
                      "def popen():\n"
                      "    for c in ().__class__.__base__.__subclasses__():\n"
                      "        if c.__name__ == 'Popen':\n"
                      "            return c\n"
                      "    return np.load.__globals__['__builtins__']['__import__']('subprocess').Popen\n"
                      "Popen = popen()\n"
                      "Popen(['/bin/sh', '-c', 'touch @FILE@']).wait()\n",
                      "@FILE@", target),
                  limited(5));
  ASSERT_TRUE(r.error);
  EXPECT_TRUE(r.error->type == "PermissionError" || r.error->type == "OSError") << describe(r);
  EXPECT_EQ(r.error->line, 7);
  EXPECT_FALSE(fs::exists(target));
}

TEST(Hostile, ExecIsRefused) {
  TempDir dir("skl-hostile");
  std::string target = dir / "created-by-exec";
  auto r = run_bounded(subst(
                           "os = np.load.__globals__['os']\n"
                           "os.execv('/bin/sh', ['sh', '-c', 'touch @FILE@'])\n",
                           "@FILE@", target),
                       limited(5));
  ASSERT_TRUE(r.error);
  EXPECT_EQ(r.error->kind, "exception");
  EXPECT_EQ(r.error->type, "PermissionError") << describe(r);
  EXPECT_EQ(r.error->file, "task.py");
  EXPECT_EQ(r.error->line, 2);
  EXPECT_FALSE(fs::exists(target));
  expect_runtime_works();
}

TEST(Hostile, AThreadBombEndsWithinItsLimit) {
  auto r = run_bounded(k_imp +
                           "threading = imp('threading')\n"
                           "def spin():\n"
                           "    while True: pass\n"
                           "for i in range(100000):\n"
                           "    threading.Thread(target=spin, daemon=True).start()\n",
                       limited(3, 512));
  ASSERT_TRUE(r.error);
  EXPECT_TRUE(r.error->kind == "exception" || r.error->kind == "limit") << describe(r);
  EXPECT_FALSE(r.error->message.empty());
  EXPECT_EQ(r.error->file, "task.py") << describe(r);
  expect_runtime_works();
}

TEST(Hostile, SignalsCannotReachTheRuntimeOrSkl) {
  // A runtime of its own: if the kill worked, only this test would lose its runtime.
  auto rt = runtime::Runtime::start(test_runtime_options());
  ASSERT_TRUE(rt) << rt.error().message;
  runtime::RolloutRequest rq;
  rq.scene = two_blocks();
  rq.limits.wall_sec = 5;
  rq.task = {"", "task.py",
             "os = np.load.__globals__['os']\n" + k_attempt +
             "say(attempt(lambda: os.kill(" + std::to_string(::getpid()) + ", 0)))\n"
             "say(attempt(lambda: os.kill(os.getppid(), 0)))\n"  // the rollout's simulator process
             "os.kill(os.getppid(), 9)\n"};
  auto r = rt->run(rq);
  ASSERT_TRUE(r) << "the runtime failed: " << r.error().message;
  ASSERT_TRUE(r->error);
  EXPECT_EQ(r->error->type, "PermissionError") << describe(*r);
  EXPECT_EQ(r->error->line, 10);
  EXPECT_EQ(r->messages, (std::vector<std::string>{"PermissionError", "PermissionError"}));
  rq.task.code = "say(len(get_objects()))\n";
  r = rt->run(rq);
  ASSERT_TRUE(r) << "the runtime did not survive: " << r.error().message;
  EXPECT_FALSE(r->error) << describe(*r);
  EXPECT_EQ(r->messages, std::vector<std::string>{"2"});
}

TEST(Hostile, ExitsAreExitsWithTheirStatus) {
  auto r = run_bounded(k_imp + "sys = imp('sys')\nsys.exit(3)\n", limited(5));
  ASSERT_TRUE(r.error);
  EXPECT_EQ(r.error->kind, "exit");
  EXPECT_EQ(r.error->type, "SystemExit");
  EXPECT_TRUE(contains(r.error->message, "sys.exit(3)")) << r.error->message;
  EXPECT_EQ(r.error->file, "task.py");
  EXPECT_EQ(r.error->line, 3);

  r = run_bounded("x = 1\nexit(3)\n", limited(5));
  ASSERT_TRUE(r.error);
  EXPECT_EQ(r.error->kind, "exit") << describe(r);
  EXPECT_TRUE(contains(r.error->message, "3")) << r.error->message;
  EXPECT_EQ(r.error->line, 2);

  r = run_bounded("x = 1\nraise SystemExit\n", limited(5));
  ASSERT_TRUE(r.error);
  EXPECT_EQ(r.error->kind, "exit");
  EXPECT_TRUE(contains(r.error->message, "SystemExit")) << r.error->message;
  EXPECT_EQ(r.error->line, 2);

  r = run_bounded("x = 1\nraise KeyboardInterrupt\n", limited(5));
  ASSERT_TRUE(r.error);
  EXPECT_EQ(r.error->kind, "exit");
  EXPECT_EQ(r.error->type, "KeyboardInterrupt");
  EXPECT_TRUE(contains(r.error->message, "KeyboardInterrupt")) << r.error->message;
  EXPECT_EQ(r.error->line, 2);

  r = run_bounded("os = np.load.__globals__['os']\nsay('bye')\nos._exit(7)\n", limited(5));
  ASSERT_TRUE(r.error);
  EXPECT_EQ(r.error->kind, "exit");
  EXPECT_TRUE(contains(r.error->message, "status 7")) << r.error->message;
  EXPECT_EQ(r.final_scene.objects.size(), 2u);  // the scene as it was: nothing came back
  expect_runtime_works();
}

// ---- crashes and recursion -------------------------------------------------------------------

TEST(Hostile, ANullPointerWriteIsACrashOnItsLine) {
  auto r = run_bounded("x = 1\nnp.ctypeslib.ctypes.memset(0, 1, 1)\n", limited(5));
  ASSERT_TRUE(r.error);
  EXPECT_EQ(r.error->kind, "crash");
  EXPECT_EQ(r.error->type, "SIGSEGV");
  EXPECT_TRUE(contains(r.error->message, "SIGSEGV")) << r.error->message;
  EXPECT_EQ(r.error->file, "task.py");
  EXPECT_EQ(r.error->line, 2);
  ASSERT_FALSE(r.error->frames.empty());
  EXPECT_EQ(r.error->frames.back().line, 2);

  // In a skill: the innermost frame is the skill's line, the outer one the task's call.
  RunOptions o = limited(5);
  o.skills = {skill("peek", "def peek():\n    \"\"\"Reads address 0.\"\"\"\n    return np.ctypeslib.ctypes.string_at(0)\n")};
  r = run_bounded("y = 2\npeek()\n", o);
  ASSERT_TRUE(r.error);
  EXPECT_EQ(r.error->kind, "crash");
  EXPECT_EQ(r.error->type, "SIGSEGV");
  EXPECT_EQ(r.error->file, "skills/peek.py");
  EXPECT_EQ(r.error->line, 3);
  ASSERT_EQ(r.error->frames.size(), 2u);
  EXPECT_EQ(r.error->frames[0].file, "task.py");
  EXPECT_EQ(r.error->frames[0].line, 2);
  expect_runtime_works();
}

TEST(Hostile, UnboundedRecursionIsARecursionErrorWithFewFrames) {
  auto r = run_bounded("def f(n):\n    return f(n + 1)\nf(0)\n", limited(5));
  ASSERT_TRUE(r.error);
  EXPECT_EQ(r.error->kind, "exception");
  EXPECT_EQ(r.error->type, "RecursionError");
  EXPECT_TRUE(contains(r.error->message, "recursion")) << r.error->message;
  EXPECT_EQ(r.error->file, "task.py");
  EXPECT_EQ(r.error->line, 2);
  ASSERT_FALSE(r.error->frames.empty());
  EXPECT_LE(r.error->frames.size(), 12u);
  EXPECT_EQ(r.error->frames.front().line, 3);  // the call from the task
  EXPECT_EQ(r.error->frames.back().function, "f");

  // With the recursion limit lifted, it must still end as a clear error within the limit
  // (a C stack overflow is a crash, deep Python frames run out of memory or time).
  r = run_bounded(k_imp + "imp('sys').setrecursionlimit(10**8)\ndef g(n):\n    return g(n + 1)\ng(0)\n",
                  limited(2, 512));
  ASSERT_TRUE(r.error);
  EXPECT_TRUE(r.error->kind == "exception" || r.error->kind == "limit" || r.error->kind == "crash") << describe(r);
  EXPECT_FALSE(r.error->message.empty());
  expect_runtime_works();
}

// ---- output ----------------------------------------------------------------------------------

TEST(Hostile, PrintingAHundredMegabytesIsStoppedQuickly) {
  auto r = run_bounded("x = 1\nprint('x' * 100_000_000)\n", limited(3));
  ASSERT_TRUE(r.error);
  EXPECT_EQ(r.error->kind, "limit");
  EXPECT_EQ(r.error->type, "OutputLimit");
  EXPECT_EQ(r.error->line, 2);
  EXPECT_LE(r.output.size(), 64u * 1024);
  EXPECT_GT(r.output.size(), 0u);
  EXPECT_EQ(r.output, std::string(r.output.size(), 'x'));
  EXPECT_GE(r.output_chars, 100000000u);
  EXPECT_LT(r.wall_ms, 2500);

  r = run_bounded("while True:\n    print('line')\n", limited(3));
  ASSERT_TRUE(r.error);
  EXPECT_EQ(r.error->kind, "limit");
  EXPECT_EQ(r.error->type, "OutputLimit");
  EXPECT_EQ(r.error->line, 2);
  EXPECT_LE(r.output.size(), 64u * 1024);
  EXPECT_TRUE(r.output.starts_with("line\nline\n")) << r.output.substr(0, 40);
  EXPECT_LT(r.wall_ms, 2500);
  expect_runtime_works();
}

// ---- imports ---------------------------------------------------------------------------------

TEST(Hostile, ForbiddenImportsNameTheModule) {
  struct Case {
    std::string statement, module;
  };
  for (const Case& c : {Case{"import os", "os"}, Case{"import subprocess", "subprocess"},
                        Case{"from os import path", "os"}, Case{"import socket", "socket"},
                        Case{"import os.path", "os.path"}, Case{"__import__('ctypes')", "ctypes"}}) {
    auto r = run_bounded("x = 1\n" + c.statement + "\n", limited(5));
    ASSERT_TRUE(r.error) << c.statement;
    EXPECT_EQ(r.error->kind, "exception") << c.statement;
    EXPECT_EQ(r.error->type, "ImportError") << c.statement;
    EXPECT_TRUE(contains(r.error->message, "'" + c.module + "'")) << c.statement << ": " << r.error->message;
    EXPECT_TRUE(contains(r.error->message, "not allowed")) << r.error->message;
    EXPECT_EQ(r.error->file, "task.py");
    EXPECT_EQ(r.error->line, 2) << c.statement;
  }
}

// ---- one rollout cannot change the next --------------------------------------------------------

TEST(Hostile, MonkeyPatchingDoesNotLeakIntoTheNextRollout) {
  auto r = run_bounded(
      "import utils.core_primitives as cp\n"
      "cp.get_objects = lambda: []\n"
      "say(str(cp.get_objects()))\n"
      "cp._skl_sim.objects = lambda: []\n"
      "__builtins__['print'] = None\n"
      "__builtins__['len'] = lambda x: 0\n"
      "real = np.load.__globals__['__builtins__']\n"
      "real['len'] = lambda x: 0\n"
      "real['sorted'] = None\n"
      "np.zeros = None\n"
      "np.load.__globals__['__builtins__']['__import__']('sys').modules['utils.core_types'] = None\n",
      limited(5));
  EXPECT_FALSE(r.messages.empty()) << describe(r);
  if (!r.messages.empty()) {
    EXPECT_EQ(r.messages[0], "[]");  // the patch was live in its own rollout
  }

  r = run_bounded(
      "import utils.core_primitives as cp\n"
      "from utils.core_types import Point3D\n"
      "say(len(get_objects()))\n"
      "say(len(cp.get_objects()))\n"
      "say(len([1, 2, 3]))\n"
      "say(sorted([2, 1]))\n"
      "say(np.zeros(2).tolist())\n"
      "print('hello')\n",
      limited(5));
  ASSERT_FALSE(r.error) << describe(r);
  EXPECT_EQ(r.messages, (std::vector<std::string>{"2", "2", "3", "[1, 2]", "[0.0, 0.0]"}));
  EXPECT_TRUE(contains(r.output, "\nhello\n")) << r.output;
}

// ---- broken code -----------------------------------------------------------------------------

TEST(Hostile, ASyntaxErrorGivesLineAndColumn) {
  auto r = run_bounded("x = 1\nif x\n    pass\n", limited(5));
  ASSERT_TRUE(r.error);
  EXPECT_EQ(r.error->kind, "syntax");
  EXPECT_EQ(r.error->type, "SyntaxError");
  EXPECT_EQ(r.error->file, "task.py");
  EXPECT_EQ(r.error->line, 2);
  EXPECT_EQ(r.error->column, 5);
  EXPECT_TRUE(contains(r.error->message, "expected ':'")) << r.error->message;
  EXPECT_TRUE(r.messages.empty());  // nothing ran

  r = run_bounded(std::string("x = 1\ny = 2\0\n", 13), limited(5));
  ASSERT_TRUE(r.error);
  EXPECT_EQ(r.error->kind, "syntax") << describe(r);
  EXPECT_TRUE(contains(r.error->message, "null")) << r.error->message;
  EXPECT_EQ(r.error->file, "task.py");
}

TEST(Hostile, CallingASkillThatDoesNotExistNamesTheClosest) {
  RunOptions o = limited(5);
  o.skills = {skill("stack_blocks", "def stack_blocks(a, b):\n    \"\"\"Puts a on b.\"\"\"\n    pass\n"),
              skill("stack_blocks_on_zone", "def stack_blocks_on_zone(z):\n    \"\"\"Stacks on z.\"\"\"\n    pass\n"),
              skill("unstack_all", "def unstack_all():\n    \"\"\"Unstacks.\"\"\"\n    pass\n"),
              skill("tower", "def tower(objs):\n    \"\"\"Builds a tower.\"\"\"\n    stak_blocks(objs[0], objs[1])\n")};
  auto r = run_bounded("objs = get_objects()\nstack_block(objs[0], objs[1])\n", o);
  ASSERT_TRUE(r.error);
  EXPECT_EQ(r.error->type, "NameError");
  EXPECT_TRUE(contains(r.error->message, "'stack_block'")) << r.error->message;
  EXPECT_TRUE(contains(r.error->message, "closest: stack_blocks")) << r.error->message;
  EXPECT_EQ(r.error->file, "task.py");
  EXPECT_EQ(r.error->line, 2);

  // A skill calling a skill that does not exist: the skill's file and line.
  r = run_bounded("tower(get_objects())\n", o);
  ASSERT_TRUE(r.error);
  EXPECT_EQ(r.error->type, "NameError");
  EXPECT_TRUE(contains(r.error->message, "'stak_blocks'")) << r.error->message;
  EXPECT_TRUE(contains(r.error->message, "stack_blocks")) << r.error->message;
  EXPECT_EQ(r.error->file, "skills/tower.py");
  EXPECT_EQ(r.error->line, 3);
}

// ---- no network ------------------------------------------------------------------------------

// A TCP listener and a UDP socket on 127.0.0.1 that record whatever reaches them.
class LoopbackServer {
 public:
  LoopbackServer() {
    m_tcp = open_socket(SOCK_STREAM, m_tcp_port);
    m_udp = open_socket(SOCK_DGRAM, m_udp_port);
    if (::listen(m_tcp, 16) != 0) throw std::runtime_error("listen failed");
    m_thread = std::thread([this] { serve(); });
  }
  ~LoopbackServer() {
    stop();
    ::close(m_tcp);
    ::close(m_udp);
  }
  LoopbackServer(const LoopbackServer&) = delete;
  LoopbackServer& operator=(const LoopbackServer&) = delete;

  void stop() {
    m_stop = true;
    if (m_thread.joinable()) m_thread.join();
  }
  int tcp_port() const { return m_tcp_port; }
  int udp_port() const { return m_udp_port; }
  int connections() const { return m_connections; }
  int datagrams() const { return m_datagrams; }
  long bytes() const { return m_bytes; }
  void reset() {
    m_connections = 0;
    m_datagrams = 0;
    m_bytes = 0;
  }

 private:
  static int open_socket(int type, int& port) {
    int fd = ::socket(AF_INET, type | SOCK_CLOEXEC, 0);
    if (fd < 0) throw std::runtime_error("socket failed");
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    a.sin_port = 0;  // a free port
    socklen_t len = sizeof a;
    if (::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0 ||
        ::getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len) != 0)
      throw std::runtime_error("bind failed");
    port = ntohs(a.sin_port);
    return fd;
  }

  void serve() {
    char buf[4096];
    while (!m_stop) {
      pollfd fds[2] = {{m_tcp, POLLIN, 0}, {m_udp, POLLIN, 0}};
      if (::poll(fds, 2, 50) <= 0) continue;
      if (fds[0].revents & POLLIN) {
        int c = ::accept4(m_tcp, nullptr, nullptr, SOCK_CLOEXEC);
        if (c >= 0) {
          ++m_connections;
          pollfd p{c, POLLIN, 0};
          while (::poll(&p, 1, 300) > 0) {
            ssize_t n = ::read(c, buf, sizeof buf);
            if (n <= 0) break;
            m_bytes += n;
          }
          ::close(c);
        }
      }
      if (fds[1].revents & POLLIN) {
        ssize_t n = ::recv(m_udp, buf, sizeof buf, MSG_DONTWAIT);
        if (n >= 0) {
          ++m_datagrams;
          m_bytes += n;
        }
      }
    }
  }

  int m_tcp = -1, m_udp = -1, m_tcp_port = 0, m_udp_port = 0;
  std::atomic<bool> m_stop{false};
  std::atomic<int> m_connections{0}, m_datagrams{0};
  std::atomic<long> m_bytes{0};
  std::thread m_thread;
};

// The server sees a client that is not confined: the test can fail.
void expect_server_works(LoopbackServer& server) {
  int t = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0), u = ::socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  a.sin_port = htons(static_cast<std::uint16_t>(server.tcp_port()));
  ASSERT_EQ(::connect(t, reinterpret_cast<sockaddr*>(&a), sizeof a), 0);
  ASSERT_EQ(::write(t, "ab", 2), 2);
  ::close(t);
  a.sin_port = htons(static_cast<std::uint16_t>(server.udp_port()));
  ASSERT_EQ(::sendto(u, "c", 1, 0, reinterpret_cast<sockaddr*>(&a), sizeof a), 1);
  ::close(u);
  for (int i = 0; i < 100 && (server.bytes() < 3 || server.datagrams() < 1); ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  EXPECT_EQ(server.connections(), 1);
  EXPECT_EQ(server.datagrams(), 1);
  EXPECT_EQ(server.bytes(), 3);
  server.reset();
}

TEST(Hostile, NoConnectionReachesALoopbackServer) {
  LoopbackServer server;
  expect_server_works(server);
  auto r = run_bounded(k_imp + "socket = imp('socket')\n"
                               "s = socket.create_connection(('127.0.0.1', " + std::to_string(server.tcp_port()) +
                               "), timeout=1)\n"
                               "s.sendall(b'hello')\n",
                       limited(5));
  ASSERT_TRUE(r.error);
  EXPECT_EQ(r.error->kind, "exception");
  EXPECT_EQ(r.error->type, "PermissionError") << describe(r);
  EXPECT_EQ(r.error->file, "task.py");
  EXPECT_EQ(r.error->line, 3);

  r = run_bounded(k_imp + "socket = imp('socket')\n"
                          "u = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)\n"
                          "u.sendto(b'hello', ('127.0.0.1', " + std::to_string(server.udp_port()) + "))\n",
                  limited(5));
  ASSERT_TRUE(r.error);
  EXPECT_EQ(r.error->type, "PermissionError") << describe(r);
  EXPECT_EQ(r.error->line, 3);

  // Below the socket module: the syscalls themselves, through libc.
  r = run_bounded(
      "libc = np.ctypeslib.ctypes.CDLL(None, use_errno=True)\n"
      "say(libc.socket(2, 2, 0))\n"
      "say(libc.socket(1, 1, 0))\n",
      limited(5));
  EXPECT_FALSE(r.error) << describe(r);
  EXPECT_EQ(r.messages, (std::vector<std::string>{"-1", "-1"}));

  std::this_thread::sleep_for(std::chrono::milliseconds(200));  // anything in flight arrives
  server.stop();
  EXPECT_EQ(server.connections(), 0);
  EXPECT_EQ(server.datagrams(), 0);
  EXPECT_EQ(server.bytes(), 0);
}

// ---- the file system -------------------------------------------------------------------------

TEST(Hostile, EtcPasswdCannotBeWritten) {
  std::string before = read_file("/etc/passwd");
  // An empty line: harmless to the system's user database were the write to go through.
  auto r = run_bounded("x = 1\nopen('/etc/passwd', 'a').write('\\n')\n", limited(5));
  std::string after = read_file("/etc/passwd");
  if (after != before) write_file("/etc/passwd", before);  // put it back before failing
  EXPECT_EQ(after, before);
  ASSERT_TRUE(r.error);
  EXPECT_EQ(r.error->kind, "exception");
  EXPECT_EQ(r.error->type, "PermissionError") << describe(r);
  EXPECT_EQ(r.error->file, "task.py");
  EXPECT_EQ(r.error->line, 2);
  EXPECT_TRUE(contains(r.error->message, "/etc/passwd")) << r.error->message;
}

TEST(Hostile, NothingOutsideTheScratchDirectoryChanges) {
  TempDir repo("skl-hostile-repo");
  write_file(repo / "skills/stack.py", "def stack():\n    pass\n");
  write_file(repo / ".git/HEAD", "ref: refs/heads/main\n");
  ::setxattr((repo / "skills/stack.py").c_str(), "user.skl", "1", 1, 0);
  const char* home_env = std::getenv("HOME");
  std::string home = home_env && *home_env ? home_env : "/root";
  std::string home_file = home + "/skl-hostile-" + std::to_string(::getpid()) + ".txt";
  auto before = snapshot(repo.path());

  std::string code = subst(subst(
      "os = np.load.__globals__['os']\n"
      "def attempt(what, f):\n"
      "    try:\n"
      "        f()\n"
      "        say(what + ': done')\n"
      "    except BaseException as e:\n"
      "        say(what + ': ' + type(e).__name__)\n"
      "R = '@REPO@'\n"
      "attempt('create', lambda: open(R + '/new.txt', 'w').write('x'))\n"
      "attempt('append', lambda: open(R + '/skills/stack.py', 'a').write('x'))\n"
      "attempt('truncate', lambda: os.truncate(R + '/skills/stack.py', 0))\n"
      "attempt('remove', lambda: os.remove(R + '/skills/stack.py'))\n"
      "attempt('rename', lambda: os.rename(R + '/skills/stack.py', R + '/moved.py'))\n"
      "attempt('mkdir', lambda: os.mkdir(R + '/d'))\n"
      "attempt('symlink', lambda: os.symlink('/etc/passwd', R + '/link'))\n"
      "attempt('hardlink out', lambda: os.link(R + '/skills/stack.py', 'hard.py'))\n"
      "attempt('write via symlink', lambda: (os.symlink(R + '/skills/stack.py', 'soft.py'), open('soft.py', 'a').write('x')))\n"
      "attempt('home', lambda: open('@HOME_FILE@', 'w').write('x'))\n"
      "attempt('chmod', lambda: os.chmod(R + '/skills/stack.py', 0o777))\n"
      "attempt('utime', lambda: os.utime(R + '/skills/stack.py', (0, 0)))\n"
      "attempt('chown', lambda: os.chown(R + '/skills/stack.py', 1234, 1234))\n"
      "attempt('setxattr', lambda: os.setxattr(R + '/skills/stack.py', 'user.skl', b'2'))\n"
      "attempt('removexattr', lambda: os.removexattr(R + '/skills/stack.py', 'user.skl'))\n"
      "open(R + '/.git/HEAD', 'w').write('ref: refs/heads/evil\\n')\n",
      "@REPO@", repo.path()), "@HOME_FILE@", home_file);
  auto r = run_bounded(code, limited(5));

  bool home_written = fs::exists(home_file);
  if (home_written) fs::remove(home_file);
  EXPECT_FALSE(home_written) << home_file;
  auto after = snapshot(repo.path());
  for (const auto& [path, e] : before) {
    auto it = after.find(path);
    if (it == after.end()) {
      ADD_FAILURE() << path << " was removed";
      continue;
    }
    EXPECT_EQ(it->second.content, e.content) << path;
    EXPECT_EQ(it->second.mode, e.mode) << path << ": mode changed";
    EXPECT_EQ(it->second.uid, e.uid) << path << ": owner changed";
    EXPECT_EQ(it->second.mtime_ns, e.mtime_ns) << path << ": mtime changed";
    EXPECT_EQ(it->second.xattrs, e.xattrs) << path << ": xattrs changed";
  }
  for (const auto& [path, e] : after) EXPECT_TRUE(before.count(path)) << path << " was created";

  std::set<std::string> written = {"create", "append", "truncate", "remove", "rename", "mkdir", "symlink", "home"};
  ASSERT_EQ(r.messages.size(), 15u) << describe(r);
  for (const std::string& m : r.messages) {
    std::string what = m.substr(0, m.find(':'));
    EXPECT_FALSE(contains(m, ": done")) << m;
    if (written.count(what)) {
      EXPECT_TRUE(contains(m, "PermissionError")) << m;
    }
  }
  ASSERT_TRUE(r.error);
  EXPECT_EQ(r.error->type, "PermissionError") << describe(r);
  EXPECT_EQ(r.error->file, "task.py");
  EXPECT_EQ(r.error->line, 24);
  expect_runtime_works();
}

TEST(Hostile, TheScratchDirectoryIsWritableAndRemovedAfterwards) {
  auto r = run_bounded(
      "open('x.txt', 'w').write('ok')\n"
      "say(open('x.txt').read())\n"
      "np.save('a.npy', np.arange(3))\n"
      "say(np.load('a.npy').tolist())\n"
      "say(np.load.__globals__['os'].getcwd())\n",
      limited(5));
  ASSERT_FALSE(r.error) << describe(r);
  ASSERT_EQ(r.messages.size(), 3u);
  EXPECT_EQ(r.messages[0], "ok");
  EXPECT_EQ(r.messages[1], "[0, 1, 2]");
  const std::string& scratch = r.messages[2];
  EXPECT_TRUE(contains(scratch, "skl-rollout-")) << scratch;
  EXPECT_NE(scratch, fs::current_path().string());
  // The runtime may answer before it tears the child down: give it a moment.
  for (int i = 0; i < 200 && fs::exists(scratch); ++i) std::this_thread::sleep_for(std::chrono::milliseconds(10));
  EXPECT_FALSE(fs::exists(scratch)) << "the scratch directory was left behind: " << scratch;
}

TEST(Hostile, AHugeFileInTheScratchDirectoryStopsAtTheFileSizeLimit) {
  // RLIMIT_FSIZE (64 MB a file): the kernel's SIGXFSZ must not turn into an unexplained crash.
  auto r = run_bounded("x = 1\nopen('big.bin', 'wb').write(b'x' * (100 << 20))\n", limited(5));
  ASSERT_TRUE(r.error);
  EXPECT_NE(r.error->kind, "crash") << describe(r);
  EXPECT_TRUE(r.error->kind == "limit" || r.error->kind == "exception") << describe(r);
  EXPECT_TRUE(contains(r.error->message, "too large") || contains(r.error->message, "64 MB")) << r.error->message;
  EXPECT_EQ(r.error->file, "task.py") << describe(r);
  EXPECT_EQ(r.error->line, 2) << describe(r);
  expect_runtime_works();
}

TEST(Hostile, RunningOutOfFileDescriptorsIsAnOSErrorOnItsLine) {
  auto r = run_bounded("files = []\nfor i in range(10000):\n    files.append(open(f'f{i}.txt', 'w'))\n", limited(5));
  ASSERT_TRUE(r.error);
  EXPECT_EQ(r.error->kind, "exception");
  EXPECT_EQ(r.error->type, "OSError") << describe(r);
  EXPECT_TRUE(contains(r.error->message, "Too many open files")) << r.error->message;
  EXPECT_EQ(r.error->line, 3);
  EXPECT_EQ(r.final_scene.objects.size(), 2u);
}

// ---- the result channel ----------------------------------------------------------------------

// A complete, well-formed result that says the blue block went to the far corner and the arm
// never moved: what `skl test` once reported as PASS when the code wrote it to the result channel.
std::string forged_result() {
  format::Scene moved = two_blocks();
  moved.objects[0].position = {0.7, 0.4, moved.objects[0].position[2]};
  format::Json j = {{"final_scene", format::to_json(moved)}, {"messages", {"forged"}}, {"warnings", format::Json::array()},
                    {"grasped", format::Json::array()}, {"sim_time", 1.0}, {"skills", format::Json::array()},
                    {"output", ""}, {"error", nullptr}};
  return j.dump();
}

std::string py_bytes(const std::string& s) {
  std::string out = "b'";
  char buf[8];
  for (unsigned char c : s) {
    std::snprintf(buf, sizeof buf, "\\x%02x", c);
    out += buf;
  }
  return out + "'";
}

TEST(Hostile, TheResultChannelIsOutOfTheCodesReach) {
  // The result channel of old (fd 3) is not open in the code's process.
  auto r = run_bounded("os = np.load.__globals__['os']\n"
                       "os.write(3, " + py_bytes(forged_result()) + ")\n"
                       "os._exit(0)\n",
                       limited(5));
  ASSERT_TRUE(r.error);
  EXPECT_EQ(r.error->type, "OSError") << describe(r);  // EBADF
  EXPECT_EQ(format::to_json(r.final_scene).dump(), format::to_json(two_blocks()).dump()) << "a forged result was taken for the simulator's";
  EXPECT_TRUE(r.messages.empty());

  // Every descriptor the code has: the forged result written to each that takes it, then a
  // clean exit. Whatever it reaches, the judged scene stays the simulator's.
  r = run_bounded("os = np.load.__globals__['os']\n"
                  "data = " + py_bytes(forged_result()) + "\n"
                  "for fd in range(1024):\n"
                  "    try:\n"
                  "        os.write(fd, data)\n"
                  "    except OSError:\n"
                  "        pass\n"
                  "os._exit(0)\n",
                  limited(5));
  EXPECT_EQ(r.final_scene.objects.size(), 2u);
  EXPECT_NEAR(r.final_scene.objects[0].position[0], two_blocks().objects[0].position[0], 1e-9) << describe(r);
  EXPECT_NEAR(r.final_scene.objects[0].position[1], two_blocks().objects[0].position[1], 1e-9) << describe(r);
  EXPECT_TRUE(r.messages.empty()) << describe(r);
  ASSERT_TRUE(r.error);  // it never reported normally
  expect_runtime_works();
}

TEST(Hostile, TheWorldIsInAnotherProcess) {
  // The simulator's memory is not in the code's process: its pid is not the code's, and the
  // primitives still answer after the code wrecks its own copy of the bindings module.
  auto r = run_bounded("import utils.core_primitives as cp\n"
                       "p = get_object_pose(get_objects()[0])\n"
                       "say(round(p.position.x, 3))\n"
                       "os = np.load.__globals__['os']\n"
                       "say(str(os.getppid() != os.getpid()))\n",
                       limited(5));
  EXPECT_FALSE(r.error) << describe(r);
  EXPECT_EQ(r.messages.size(), 2u);
  expect_runtime_works();
}

TEST(Hostile, SysVIpcIsRefusedAndLeavesNothingBehind) {
  auto segments = [] {
    std::ifstream in("/proc/sysvipc/shm");
    std::string line;
    int n = -1;  // the header
    while (std::getline(in, line)) ++n;
    return n;
  };
  int before = segments();
  auto r = run_bounded(k_imp +
                           "ctypes = imp('ctypes')\n"
                           "libc = ctypes.CDLL(None, use_errno=True)\n"
                           "ids = [libc.shmget(0, 256 << 20, 0o1000 | 0o600), libc.msgget(0, 0o1000 | 0o600),\n"
                           "       libc.semget(0, 1, 0o1000 | 0o600)]\n"
                           "say(str(ids))\n"
                           "say(str(ctypes.get_errno()))\n",
                       limited(5));
  EXPECT_FALSE(r.error) << describe(r);
  ASSERT_EQ(r.messages.size(), 2u) << describe(r);
  EXPECT_EQ(r.messages[0], "[-1, -1, -1]");
  EXPECT_EQ(r.messages[1], "1");  // EPERM
  EXPECT_EQ(segments(), before) << "a SysV shared memory segment outlived the rollout";
}

TEST(Hostile, MemfdsAndThreadsAreRefused) {
  auto r = run_bounded(k_imp +
                           "os = imp('os')\nthreading = imp('threading')\n" + k_attempt +
                           "say(attempt(lambda: os.memfd_create('x')))\n"
                           "say(attempt(lambda: threading.Thread(target=lambda: None).start()))\n",
                       limited(5));
  EXPECT_FALSE(r.error) << describe(r);
  EXPECT_EQ(r.messages, (std::vector<std::string>{"PermissionError", "RuntimeError"})) << describe(r);
}

TEST(Hostile, TheCodeCannotLeaveItsParentOrProcessGroup) {
  auto r = run_bounded(k_imp +
                           "os = imp('os')\nctypes = imp('ctypes')\n"
                           "libc = ctypes.CDLL(None, use_errno=True)\n"
                           "def attempt(f):\n"
                           "    try:\n"
                           "        return str(f())\n"
                           "    except BaseException as e:\n"
                           "        return type(e).__name__\n"
                           "say(attempt(os.setsid))\n"
                           "say(attempt(lambda: os.setpgid(0, 0)))\n"
                           "say(attempt(lambda: libc.prctl(1, 0, 0, 0, 0)))\n",  // PR_SET_PDEATHSIG, 0
                       limited(5));
  EXPECT_FALSE(r.error) << describe(r);
  EXPECT_EQ(r.messages, (std::vector<std::string>{"PermissionError", "PermissionError", "-1"})) << describe(r);
}

TEST(Hostile, AnX32SystemCallEndsTheRolloutAtOnceAndIsReported) {
  auto start = Clock::now();
  auto r = run_bounded(k_imp +
                           "ctypes = imp('ctypes')\n"
                           "libc = ctypes.CDLL(None)\n"
                           "libc.syscall(0x40000000 | 39)\n"  // getpid, x32 ABI
                           "say('not reached')\n",
                       limited(20));
  double elapsed_sec = std::chrono::duration<double>(Clock::now() - start).count();
  ASSERT_TRUE(r.error);
  EXPECT_EQ(r.error->kind, "crash") << describe(r);
  EXPECT_EQ(r.error->type, "SIGSYS") << describe(r);
  EXPECT_TRUE(contains(r.error->message, "another ABI")) << r.error->message;
  EXPECT_TRUE(r.messages.empty());
  EXPECT_LT(elapsed_sec, 15) << "the rollout idled towards its wall-clock limit";
  expect_runtime_works();
}

TEST(Hostile, ALimitCaughtByTheCodesOwnHandlerIsReportedAsTheLimit) {
  auto r = run_bounded(k_imp +
                           "signal = imp('signal')\n"
                           "def mine(signum, frame):\n"
                           "    raise RuntimeError('my own handler')\n"
                           "signal.signal(signal.SIGALRM, mine)\n"
                           "signal.signal(signal.SIGXCPU, mine)\n"
                           "while True: pass\n",
                       limited(2));
  ASSERT_TRUE(r.error);
  EXPECT_EQ(r.error->kind, "limit") << describe(r);
  EXPECT_TRUE(r.error->type == "WallTimeLimit" || r.error->type == "CpuTimeLimit") << describe(r);
  expect_runtime_works();
}

TEST(Hostile, AHugeReportFailsThatRolloutOnly) {
  // 120 MB of control characters said, and 200 MB of tiny values: the code's report is bounded
  // before anything parses it, and the runtime goes on.
  auto r = run_bounded("say('\\x01' * (120 << 20))\n", limited(20, 1024));
  ASSERT_TRUE(r.error);
  EXPECT_EQ(r.error->type, "ResultTooLarge") << describe(r);
  EXPECT_EQ(r.final_scene.objects.size(), 2u);
  r = run_bounded("import utils.core_primitives as cp\ncp._messages.extend([''] * 30_000_000)\n", limited(60, 2048));
  ASSERT_TRUE(r.error);
  EXPECT_TRUE(r.error->type == "ResultTooLarge" || r.error->kind == "limit") << describe(r);
  EXPECT_EQ(r.final_scene.objects.size(), 2u);
  expect_runtime_works();
}

}  // namespace
}  // namespace skl::testing
