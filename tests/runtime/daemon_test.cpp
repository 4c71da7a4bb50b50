// The persistent runtime (skl-runtime --serve): a second start reuses it, a killed one is
// replaced, concurrent starts share one, it idles out, and a directory others can enter is never
// used. Each test has a private XDG_RUNTIME_DIR, so its daemon is its own.
#include <signal.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <thread>

#include "tests/runtime/fixture.h"

namespace skl::testing {
namespace {

namespace fs = std::filesystem;

class Daemon : public ::testing::Test {
 protected:
  void SetUp() override {
    char tmpl[] = "/tmp/skl-daemon-test.XXXXXX";
    ASSERT_NE(::mkdtemp(tmpl), nullptr);
    m_dir = tmpl;
    if (const char* old = std::getenv("XDG_RUNTIME_DIR")) m_old = old;
    ::setenv("XDG_RUNTIME_DIR", m_dir.c_str(), 1);
  }
  void TearDown() override {
    for (pid_t pid : m_daemons) ::kill(pid, SIGKILL);
    if (m_old) ::setenv("XDG_RUNTIME_DIR", m_old->c_str(), 1);
    else ::unsetenv("XDG_RUNTIME_DIR");
    std::error_code ec;
    fs::remove_all(m_dir, ec);
  }

  runtime::RuntimeOptions options(double idle_sec = 60) {
    runtime::RuntimeOptions o = test_runtime_options();
    o.daemon = true;
    o.idle_sec = idle_sec;
    return o;
  }

  // Runs one rollout in rt and checks it worked; returns the serving daemon's pid (0: none).
  pid_t use(runtime::Runtime& rt) {
    runtime::RolloutRequest rq;
    rq.scene = two_blocks();
    rq.task = {"", "task.py", "say(len(get_objects()))\n"};
    auto r = rt.run(rq);
    EXPECT_TRUE(r) << (r ? "" : r.error().message);
    if (r) {
      EXPECT_EQ(r->messages, std::vector<std::string>{"2"});
    }
    if (!rt.info().contains("daemon")) return 0;
    pid_t pid = rt.info().at("daemon").at("pid").get<pid_t>();
    m_daemons.push_back(pid);
    return pid;
  }

  // Running, not a zombie (whether init reaps it soon is not ours to test).
  static bool alive(pid_t pid) {
    std::ifstream f("/proc/" + std::to_string(pid) + "/stat");
    std::string stat;
    if (!std::getline(f, stat)) return false;
    auto paren = stat.rfind(')');
    return paren != std::string::npos && paren + 2 < stat.size() && stat[paren + 2] != 'Z';
  }

  std::string m_dir;
  std::optional<std::string> m_old;
  std::vector<pid_t> m_daemons;
};

TEST_F(Daemon, TheSecondStartReusesTheRunningRuntime) {
  pid_t first = 0;
  {
    auto rt = runtime::Runtime::start(options());
    ASSERT_TRUE(rt) << rt.error().message;
    EXPECT_TRUE(rt->info().at("daemon").at("started").get<bool>());
    first = use(*rt);
    ASSERT_GT(first, 0);
  }
  EXPECT_TRUE(alive(first)) << "the persistent runtime must outlive its first client";
  auto rt = runtime::Runtime::start(options());
  ASSERT_TRUE(rt) << rt.error().message;
  EXPECT_FALSE(rt->info().at("daemon").at("started").get<bool>());
  EXPECT_EQ(use(*rt), first);
  // The socket lives in the private directory, and only the user can enter it.
  struct stat st{};
  ASSERT_EQ(::stat((m_dir + "/skl").c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 077, 0u);
}

TEST_F(Daemon, AKilledRuntimeIsReplaced) {
  pid_t first = 0;
  {
    auto rt = runtime::Runtime::start(options());
    ASSERT_TRUE(rt) << rt.error().message;
    first = use(*rt);
  }
  ASSERT_GT(first, 0);
  ASSERT_EQ(::kill(first, SIGKILL), 0);
  for (int i = 0; i < 500 && alive(first); ++i) ::usleep(10000);  // reaped by init
  // Its socket file is still there; the next start must notice it is stale.
  auto rt = runtime::Runtime::start(options());
  ASSERT_TRUE(rt) << rt.error().message;
  EXPECT_TRUE(rt->info().at("daemon").at("started").get<bool>());
  pid_t second = use(*rt);
  EXPECT_GT(second, 0);
  EXPECT_NE(second, first);
}

TEST_F(Daemon, ConcurrentStartsShareOneRuntime) {
  constexpr int n = 3;
  std::vector<pid_t> pids(n, 0);
  std::vector<std::string> errors(n);
  std::vector<std::thread> threads;
  for (int i = 0; i < n; ++i)
    threads.emplace_back([&, i] {
      auto rt = runtime::Runtime::start(options());
      if (!rt) {
        errors[i] = rt.error().message;
        return;
      }
      if (rt->info().contains("daemon")) pids[i] = rt->info().at("daemon").at("pid").get<pid_t>();
      runtime::RolloutRequest rq;
      rq.scene = two_blocks();
      rq.task = {"", "task.py", "say('ok')\n"};
      auto r = rt->run(rq);
      if (!r) errors[i] = r.error().message;
    });
  for (auto& t : threads) t.join();
  for (int i = 0; i < n; ++i) {
    EXPECT_EQ(errors[i], "") << "start " << i;
    if (pids[i] > 0) m_daemons.push_back(pids[i]);
  }
  ASSERT_GT(pids[0], 0);
  EXPECT_EQ(pids[1], pids[0]);
  EXPECT_EQ(pids[2], pids[0]);
}

TEST_F(Daemon, ItExitsWhenIdleAndRemovesItsSocket) {
  pid_t pid = 0;
  std::string socket;
  {
    auto rt = runtime::Runtime::start(options(1));
    ASSERT_TRUE(rt) << rt.error().message;
    pid = use(*rt);
    socket = rt->info().at("daemon").at("socket").get<std::string>();
    EXPECT_TRUE(fs::exists(socket));
    ::usleep(1500000);
    EXPECT_TRUE(alive(pid)) << "a runtime with a client must not idle out";
  }
  for (int i = 0; i < 1500 && alive(pid); ++i) ::usleep(10000);
  EXPECT_FALSE(alive(pid));
  EXPECT_FALSE(fs::exists(socket));
  EXPECT_FALSE(fs::exists(socket + ".lock"));
  // And the next start brings one up again.
  auto rt = runtime::Runtime::start(options());
  ASSERT_TRUE(rt) << rt.error().message;
  EXPECT_TRUE(rt->info().at("daemon").at("started").get<bool>());
  EXPECT_GT(use(*rt), 0);
}

TEST_F(Daemon, ALostConnectionIsAnErrorNotSigpipe) {
  // This test binary, unlike skl, does not ignore SIGPIPE: writing to the dead connection must
  // still come back as an error.
  auto rt = runtime::Runtime::start(options());
  ASSERT_TRUE(rt) << rt.error().message;
  pid_t daemon = use(*rt);
  ASSERT_GT(daemon, 0);
  std::ifstream f("/proc/" + std::to_string(daemon) + "/task/" + std::to_string(daemon) + "/children");
  std::vector<pid_t> handlers;
  for (pid_t p; f >> p;) handlers.push_back(p);
  ASSERT_FALSE(handlers.empty()) << "no connection process under the daemon";
  for (pid_t p : handlers) ::kill(p, SIGKILL);
  ::usleep(200000);
  runtime::RolloutRequest rq;
  rq.scene = two_blocks();
  rq.task = {"", "task.py", "say('hi')\n"};
  for (int i = 0; i < 3; ++i) {  // the first write may still land in the socket buffer
    auto r = rt->run(rq);
    ASSERT_FALSE(r) << "a rollout on a dead connection succeeded";
    EXPECT_NE(r.error().message.find("the Python runtime"), std::string::npos) << r.error().message;
  }
  EXPECT_TRUE(alive(daemon)) << "the daemon outlives a lost connection";
}

TEST_F(Daemon, ADirectoryOthersCanEnterIsNotUsed) {
  ASSERT_EQ(::mkdir((m_dir + "/skl").c_str(), 0777), 0);
  ASSERT_EQ(::chmod((m_dir + "/skl").c_str(), 0777), 0);
  auto rt = runtime::Runtime::start(options());
  ASSERT_TRUE(rt) << rt.error().message;
  EXPECT_FALSE(rt->info().contains("daemon"));  // a runtime of its own
  EXPECT_EQ(use(*rt), 0);
  EXPECT_TRUE(fs::is_empty(m_dir + "/skl"));
}

TEST_F(Daemon, DisabledMeansARuntimeOfItsOwn) {
  auto o = options();
  o.daemon = false;
  auto rt = runtime::Runtime::start(o);
  ASSERT_TRUE(rt) << rt.error().message;
  EXPECT_FALSE(rt->info().contains("daemon"));
  EXPECT_EQ(use(*rt), 0);
  EXPECT_FALSE(fs::exists(m_dir + "/skl"));
}

}  // namespace
}  // namespace skl::testing
