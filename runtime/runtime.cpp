#include "runtime/runtime.h"

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <spawn.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <map>
#include <regex>

#include "repo_format/sha256.h"
#include "runtime/identity.h"
#include "runtime/protocol.h"
#include "runtime/world_link.h"


namespace skl::runtime {

using format::Json;

namespace {

constexpr size_t k_output_keep = 64 * 1024;

Error env_error(std::string msg, std::string hint = "") {
  return Error{ErrorKind::environment, std::move(msg), std::move(hint)};
}

std::string signal_name(int sig) {
  switch (sig) {
    case SIGSEGV: return "SIGSEGV";
    case SIGBUS: return "SIGBUS";
    case SIGABRT: return "SIGABRT";
    case SIGFPE: return "SIGFPE";
    case SIGILL: return "SIGILL";
    case SIGKILL: return "SIGKILL";
    case SIGXCPU: return "SIGXCPU";
    case SIGSYS: return "SIGSYS";
    default: return "signal " + std::to_string(sig);
  }
}

// faulthandler's report: 'File "task.py", line 3 in <module>', most recent call first.
std::string source_line(const std::map<std::string, std::string>& sources, const std::string& file, int line) {
  auto it = sources.find(file);
  if (it == sources.end() || line < 1) return "";
  size_t pos = 0;
  for (int i = 1; i < line && pos != std::string::npos; ++i) {
    pos = it->second.find('\n', pos);
    if (pos != std::string::npos) ++pos;
  }
  if (pos == std::string::npos || pos >= it->second.size()) return "";
  std::string l = it->second.substr(pos, it->second.find('\n', pos) - pos);
  size_t a = l.find_first_not_of(" \t"), b = l.find_last_not_of(" \t\r");
  return a == std::string::npos ? "" : l.substr(a, b - a + 1);
}

std::vector<TraceFrame> fault_frames(const std::string& text, const std::map<std::string, std::string>& sources) {
  std::vector<TraceFrame> frames;
  static const std::regex line_re(R"re(File "([^"]*)", line (\d+) in (\S+))re");
  for (auto it = std::sregex_iterator(text.begin(), text.end(), line_re); it != std::sregex_iterator(); ++it) {
    std::string file = (*it)[1];
    if (!sources.count(file)) continue;
    int line = std::stoi((*it)[2]);
    frames.insert(frames.begin(), TraceFrame{file, (*it)[3], source_line(sources, file, line), line});
    if (frames.size() >= 12) break;
  }
  return frames;
}

// ---- validation of what the child sent (untrusted) ------------------------------------------

struct Bad : std::runtime_error {
  using std::runtime_error::runtime_error;
};

const Json& member(const Json& j, const char* key) {
  auto it = j.find(key);
  if (it == j.end()) throw Bad(std::string("missing '") + key + "'");
  return *it;
}
std::string str(const Json& j, const char* key, size_t max = 1 << 20) {
  const Json& v = member(j, key);
  if (!v.is_string()) throw Bad(std::string("'") + key + "' is not a string");
  std::string s = v.get<std::string>();
  if (s.size() > max) s.resize(max);
  return s;
}
double num(const Json& v, const char* what) {
  if (!v.is_number()) throw Bad(std::string(what) + " is not a number");
  double d = v.get<double>();
  if (!std::isfinite(d)) throw Bad(std::string(what) + " is not finite");
  return d;
}
int small_int(const Json& j, const char* key) {
  auto it = j.find(key);
  if (it == j.end() || it->is_null()) return 0;
  if (!it->is_number_integer()) throw Bad(std::string("'") + key + "' is not an integer");
  long long v = it->get<long long>();
  return static_cast<int>(std::clamp<long long>(v, 0, 1 << 30));
}
std::vector<std::string> strings(const Json& j, const char* key, size_t max_items, size_t max_len) {
  std::vector<std::string> out;
  auto it = j.find(key);
  if (it == j.end()) return out;
  if (!it->is_array()) throw Bad(std::string("'") + key + "' is not a list");
  for (const Json& v : *it) {
    if (out.size() >= max_items) break;
    if (!v.is_string()) throw Bad(std::string("'") + key + "' holds a non-string");
    std::string s = v.get<std::string>();
    if (s.size() > max_len) s.resize(max_len);
    out.push_back(std::move(s));
  }
  return out;
}

CodeError code_error_from(const Json& e) {
  if (!e.is_object()) throw Bad("'error' is not an object");
  CodeError ce;
  ce.kind = str(e, "kind", 32);
  static const char* kinds[] = {"exception", "syntax", "limit", "exit", "crash"};
  if (std::find_if(std::begin(kinds), std::end(kinds), [&](const char* k) { return ce.kind == k; }) == std::end(kinds))
    throw Bad("unknown error kind '" + ce.kind + "'");
  ce.type = str(e, "type", 200);
  ce.message = str(e, "message", 4000);
  ce.file = e.contains("file") ? str(e, "file", 1000) : "";
  ce.line = small_int(e, "line");
  ce.column = small_int(e, "column");
  if (e.contains("frames")) {
    const Json& fr = e.at("frames");
    if (!fr.is_array()) throw Bad("'frames' is not a list");
    for (const Json& f : fr) {
      if (ce.frames.size() >= 50) break;
      if (!f.is_object()) throw Bad("a frame is not an object");
      ce.frames.push_back({str(f, "file", 1000), str(f, "function", 200), str(f, "text", 1000), small_int(f, "line")});
    }
  }
  return ce;
}

sim::Pose pose7(const Json& a, const char* what) {
  if (!a.is_array() || a.size() != 7) throw Bad(std::string(what) + " is not 7 numbers");
  double v[7];
  for (int i = 0; i < 7; ++i) v[i] = num(a[i], what);
  return {{v[0], v[1], v[2]}, sim::normalized(sim::Quat{v[3], v[4], v[5], v[6]})};
}

sim::Trajectory trajectory_from(const Json& t, const format::Scene& scene) {
  sim::Trajectory out;
  out.ids = strings(t, "ids", 10000, 200);
  if (out.ids.size() != scene.objects.size()) throw Bad("trajectory ids do not match the scene");
  for (size_t i = 0; i < out.ids.size(); ++i)
    if (out.ids[i] != scene.objects[i].id) throw Bad("trajectory ids do not match the scene");
  const Json& frames = member(t, "frames");
  if (!frames.is_array()) throw Bad("trajectory frames is not a list");
  double last_t = -1;
  for (const Json& f : frames) {
    sim::TrajectoryFrame tf;
    tf.t = num(member(f, "t"), "a frame time");
    if (tf.t < last_t) throw Bad("trajectory frames are not in time order");
    last_t = tf.t;
    const Json& objs = member(f, "objects");
    if (!objs.is_array() || objs.size() != out.ids.size()) throw Bad("a trajectory frame has the wrong object count");
    for (const Json& o : objs) tf.objects.push_back(pose7(o, "an object pose"));
    tf.tool = pose7(member(f, "tool"), "the tool pose");
    const Json& q = member(f, "joints");
    if (!q.is_array() || q.size() != 6) throw Bad("joints is not 6 numbers");
    for (int i = 0; i < 6; ++i) tf.joints[i] = num(q[i], "a joint angle");
    const Json& held = member(f, "held");
    if (!held.is_number_integer()) throw Bad("held is not an integer");
    tf.held = static_cast<int>(std::clamp<long long>(held.get<long long>(), -1, static_cast<long long>(out.ids.size()) - 1));
    tf.suction = member(f, "suction").is_boolean() && member(f, "suction").get<bool>();
    out.frames.push_back(std::move(tf));
  }
  return out;
}

}  // namespace

Result<RolloutResult> result_from_json(const Json& j, const format::Scene& scene) {
  try {
    if (!j.is_object()) throw Bad("not an object");
    RolloutResult r;
    r.initial_scene = scene;
    r.messages = strings(j, "messages", 10000, 10000);
    r.output = str(j, "output", k_output_keep);
    if (j.contains("output_chars")) r.output_chars = static_cast<std::uint64_t>(std::max(0.0, num(j.at("output_chars"), "output_chars")));
    r.skills = strings(j, "skills", 10000, 200);
    r.warnings = strings(j, "warnings", 1000, 2000);
    r.grasped = strings(j, "grasped", 100000, 200);
    r.sim_time = std::max(0.0, num(member(j, "sim_time"), "sim_time"));
    if (j.contains("error") && !j.at("error").is_null()) r.error = code_error_from(j.at("error"));
    auto fin = format::scene_from_json(member(j, "final_scene"), "the rollout's final scene");
    if (!fin) throw Bad(fin.error().message);
    // The final scene must be the initial one moved: same objects, same shapes.
    if (fin->objects.size() != scene.objects.size()) throw Bad("the final scene has other objects than the scene");
    for (size_t i = 0; i < scene.objects.size(); ++i) {
      const auto& a = scene.objects[i];
      const auto& b = fin->objects[i];
      if (a.id != b.id || a.type != b.type || a.size != b.size || a.color != b.color)
        throw Bad("object '" + b.id + "' of the final scene is not the scene's");
      for (double c : b.position)
        if (!std::isfinite(c)) throw Bad("object '" + b.id + "' has a position that is not finite");
    }
    for (const auto& id : r.grasped)
      if (std::none_of(scene.objects.begin(), scene.objects.end(), [&](const format::SceneObject& o) { return o.id == id; }))
        throw Bad("'grasped' names '" + id + "', which is not an object of the scene");
    r.final_scene = std::move(*fin);
    r.final_scene.name = scene.name;
    if (j.contains("trajectory")) r.trajectory = trajectory_from(j.at("trajectory"), scene);
    if (j.contains("phases_ms") && j.at("phases_ms").is_object())
      for (const char* k : {"warm_up", "waited", "request", "confine", "world", "runner", "end_abs"})
        if (j.at("phases_ms").contains(k)) r.phases_ms[k] = num(j.at("phases_ms").at(k), "a phase time");
    return r;
  } catch (const Bad& e) {
    return Error{ErrorKind::failed, std::string("the rollout sent back a malformed result (") + e.what() + ")",
                 "the code may have written to the runtime's result channel"};
  } catch (const std::exception& e) {
    return Error{ErrorKind::failed, std::string("the rollout sent back a malformed result (") + e.what() + ")",
                 "the code may have written to the runtime's result channel"};
  }
}

std::string find_runtime_executable() {
  if (const char* env = std::getenv("SKL_RUNTIME"); env && *env) return env;
  std::error_code ec;
  auto self = std::filesystem::read_symlink("/proc/self/exe", ec);
  if (ec) return "skl-runtime";
  auto dir = self.parent_path();
  for (auto candidate : {dir / "skl-runtime", dir / "../cli/skl-runtime", dir / "../libexec/skl/skl-runtime"})
    if (std::filesystem::exists(candidate, ec)) return candidate.lexically_normal().string();
  return (dir / "skl-runtime").string();
}

struct Runtime::Impl {
  pid_t pid = -1;
  int sock = -1;
  Json info;
  std::uint64_t next_id = 1;
  struct Pending {
    format::Scene scene;
    std::map<std::string, std::string> sources;  // file -> code, for tracebacks of crashes
    Limits limits;
  };
  std::map<std::uint64_t, Pending> pending;
  std::map<std::uint64_t, Json> parked;  // answers that arrived while waiting for another

  ~Impl() {
    if (sock >= 0) {
      proto::send_message(sock, Json({{"op", "shutdown"}}).dump(), true);
      ::close(sock);
    }
    if (pid > 0) {
      // It exits on the shutdown message or the closed socket; do not wait forever.
      for (int i = 0; i < 200; ++i) {
        if (::waitpid(pid, nullptr, WNOHANG) == pid) return;
        ::usleep(5000);
      }
      ::kill(pid, SIGKILL);
      ::waitpid(pid, nullptr, 0);
    }
  }

  // Waits until a message can be read; "interrupted" once `cancel` is set.
  Status wait_readable(const std::atomic<bool>* cancel) {
    if (!cancel) return ok();
    for (;;) {
      if (cancel->load()) return Error{ErrorKind::failed, "interrupted", ""};
      struct pollfd p {sock, POLLIN, 0};
      int n = ::poll(&p, 1, 100);
      if (n > 0) return ok();
      if (n < 0 && errno != EINTR) return env_error(std::string("waiting for the Python runtime: ") + std::strerror(errno));
    }
  }

  Result<Json> receive(const std::atomic<bool>* cancel = nullptr) {
    SKL_TRY_STATUS(wait_readable(cancel));
    std::string msg;
    if (!proto::recv_message(sock, msg))
      return env_error("the Python runtime (skl-runtime) stopped unexpectedly" +
                       std::string(errno ? std::string(": ") + std::strerror(errno) : std::string()));
    Json j = Json::parse(msg, nullptr, false);
    if (j.is_discarded() || !j.is_object()) return env_error("the Python runtime sent a malformed message");
    return j;
  }

  Result<Json> receive_for(std::uint64_t id, const std::atomic<bool>* cancel = nullptr) {
    if (auto it = parked.find(id); it != parked.end()) {
      Json j = std::move(it->second);
      parked.erase(it);
      return j;
    }
    for (;;) {
      SKL_TRY(Json j, receive(cancel));
      std::uint64_t got = j.value("id", 0ull);
      if (got == id) return j;
      parked[got] = std::move(j);
    }
  }
};

Runtime::Runtime(std::unique_ptr<Impl> impl) : m_impl(std::move(impl)) {}
Runtime::Runtime(Runtime&&) noexcept = default;
Runtime& Runtime::operator=(Runtime&&) noexcept = default;
Runtime::~Runtime() = default;

std::string runtime_identity(const std::string& executable) {
  std::string exe = executable.empty() ? find_runtime_executable() : executable;
  std::string id;
  auto add = [&id](const std::string& path) {
    std::error_code ec;
    auto real = std::filesystem::canonical(path, ec);
    struct stat st{};
    id += (ec ? path : real.string()) + '=';
    if (!ec && ::stat(real.c_str(), &st) == 0)
      id += std::to_string(st.st_dev) + ':' + std::to_string(st.st_ino) + ':' + std::to_string(st.st_size) + ':' +
            std::to_string(st.st_mtim.tv_sec) + '.' + std::to_string(st.st_mtim.tv_nsec);
    id += '\n';
  };
  add(exe);
  add("/usr/bin/python3");  // the interpreter the runtime embeds, upgraded with its library
  for (const char* dir : {"/usr/lib/python3/dist-packages", "/usr/lib/python3/dist-packages/numpy",
                          "/usr/lib/python3/dist-packages/scipy"})
    add(dir);  // a directory's mtime moves when a package upgrade replaces its files
  return id;
}

namespace {

// A trimmed environment for skl-runtime: skill code must not see skl's (API keys live there).
struct RuntimeEnv {
  std::vector<std::string> strings = {"PATH=/usr/bin:/bin", "LANG=C.UTF-8", "HOME=/nonexistent"};
  std::vector<char*> ptrs;
  RuntimeEnv() {
    for (auto& e : strings) ptrs.push_back(e.data());
    ptrs.push_back(nullptr);
  }
};

std::vector<char*> argv_of(std::vector<std::string>& args) {
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  return argv;
}

bool daemon_enabled(const RuntimeOptions& opts) {
  if (opts.daemon) return *opts.daemon;
  const char* env = std::getenv("SKL_RUNTIME_DAEMON");
  return !(env && (std::string(env) == "0" || std::string(env) == "no" || std::string(env) == "off"));
}

double daemon_idle_sec(const RuntimeOptions& opts) {
  if (opts.idle_sec > 0) return opts.idle_sec;
  if (const char* env = std::getenv("SKL_RUNTIME_IDLE_SEC"); env && *env) {
    char* end = nullptr;
    double v = std::strtod(env, &end);
    if (end && *end == '\0' && v > 0 && v <= 7 * 24 * 3600) return v;
  }
  return 600;
}

// The persistent runtime's socket for this skl-runtime: what it runs on is in the name, so a
// rebuilt runtime or an upgraded numpy gets a daemon of its own and the old one idles out. The
// directory is the user's alone, checked.
std::optional<std::string> daemon_socket(const std::string& exe) {
  std::string key = runtime_identity(exe);
  std::string dir;
  if (const char* xdg = std::getenv("XDG_RUNTIME_DIR"); xdg && *xdg == '/') dir = std::string(xdg) + "/skl";
  else dir = "/tmp/skl-" + std::to_string(::getuid());
  if (::mkdir(dir.c_str(), 0700) != 0 && errno != EEXIST) return std::nullopt;
  struct stat ds{};
  if (::lstat(dir.c_str(), &ds) != 0 || !S_ISDIR(ds.st_mode) || ds.st_uid != ::getuid() || (ds.st_mode & 077))
    return std::nullopt;  // someone else's, or open to others: no daemon rather than a shared one
  std::string path = dir + "/runtime-" + format::sha256_hex(key).substr(0, 16) + ".sock";
  if (path.size() >= sizeof(sockaddr_un::sun_path)) return std::nullopt;
  return path;
}

int connect_unix(const std::string& path) {
  int fd = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
  if (fd < 0) return -1;
  sockaddr_un addr{};
  addr.sun_family = AF_UNIX;
  std::memcpy(addr.sun_path, path.c_str(), path.size() + 1);
  if (::connect(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) == 0) return fd;
  ::close(fd);
  return -1;
}

// Starts `skl-runtime --serve`, which returns once its socket is bound (or one is already running).
bool spawn_daemon(const std::string& exe, const std::string& path, double idle_sec) {
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addopen(&fa, 0, "/dev/null", O_RDONLY, 0);
  posix_spawn_file_actions_addopen(&fa, 1, "/dev/null", O_WRONLY, 0);
  posix_spawn_file_actions_addopen(&fa, 2, "/dev/null", O_WRONLY, 0);
  std::vector<std::string> args = {exe, "--serve", path, "--idle", std::to_string(idle_sec)};
  auto argv = argv_of(args);
  RuntimeEnv env;
  pid_t pid = -1;
  int rc = posix_spawn(&pid, exe.c_str(), &fa, nullptr, argv.data(), env.ptrs.data());
  posix_spawn_file_actions_destroy(&fa);
  if (rc != 0) return false;
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  return WIFEXITED(status) && WEXITSTATUS(status) == 0;
}

}  // namespace

// A connection to the persistent runtime, started first when none runs. Any failure on the way
// (no private directory, the daemon cannot start or dies) returns nothing: the caller then starts
// a runtime of its own, which reports the real problem if there is one.
std::unique_ptr<Runtime::Impl> Runtime::connect_daemon(const std::string& exe, const std::string& scratch,
                                                       double idle_sec) {
  auto path = daemon_socket(exe);
  if (!path) return nullptr;
  int fd = connect_unix(*path);
  bool started = false;
  if (fd < 0) {
    if (!spawn_daemon(exe, *path, idle_sec)) return nullptr;
    started = true;
    // Bound when spawn_daemon returns, unless another skl's daemon holds the lock and is binding.
    for (int i = 0; fd < 0 && i < 100; ++i) {
      fd = connect_unix(*path);
      if (fd < 0) ::usleep(20000);
    }
    if (fd < 0) return nullptr;
  }
  auto impl = std::make_unique<Impl>();
  impl->sock = fd;
  if (!proto::send_message(fd, Json({{"op", "hello"}, {"scratch", scratch}}).dump(), true)) return nullptr;
  // A running daemon answers at once (it only forks); one just started first imports numpy and
  // scipy. A daemon that does not answer in time (stopped, overloaded) is given up on.
  pollfd p{fd, POLLIN, 0};
  if (::poll(&p, 1, started ? 120000 : 10000) <= 0) return nullptr;
  auto ready = impl->receive();
  if (!ready || !ready->value("ready", false)) return nullptr;
  impl->info = *ready;
  impl->info["daemon"]["socket"] = *path;
  impl->info["daemon"]["started"] = started;
  return impl;
}

Result<Runtime> Runtime::start(const RuntimeOptions& opts) {
  std::string exe = opts.executable.empty() ? find_runtime_executable() : opts.executable;
  if (::access(exe.c_str(), X_OK) != 0)
    return env_error("cannot find the Python runtime '" + exe + "': " + std::strerror(errno),
                     "it is built next to skl (skl-runtime); set SKL_RUNTIME to its path");
  std::string scratch = opts.scratch_parent;
  if (scratch.empty()) {
    const char* tmp = std::getenv("TMPDIR");
    scratch = tmp && *tmp ? tmp : "/tmp";
  }
  if (daemon_enabled(opts)) {
    std::error_code ec;
    auto abs = std::filesystem::absolute(scratch, ec);
    if (!ec)
      if (auto impl = connect_daemon(exe, abs.string(), daemon_idle_sec(opts))) return Runtime(std::move(impl));
  }
  int sv[2];
  if (::socketpair(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0, sv) != 0)
    return env_error(std::string("socketpair: ") + std::strerror(errno));
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_adddup2(&fa, sv[1], 3);
  posix_spawn_file_actions_addopen(&fa, 0, "/dev/null", O_RDONLY, 0);
  posix_spawn_file_actions_addopen(&fa, 1, "/dev/null", O_WRONLY, 0);
  std::vector<std::string> args = {exe, "--fd", "3", "--scratch", scratch};
  auto argv = argv_of(args);
  auto impl = std::make_unique<Impl>();
  RuntimeEnv env;
  int rc = posix_spawn(&impl->pid, exe.c_str(), &fa, nullptr, argv.data(), env.ptrs.data());
  posix_spawn_file_actions_destroy(&fa);
  ::close(sv[1]);
  if (rc != 0) {
    ::close(sv[0]);
    impl->pid = -1;
    return env_error("cannot start the Python runtime '" + exe + "': " + std::strerror(rc));
  }
  impl->sock = sv[0];
  pollfd p{impl->sock, POLLIN, 0};
  if (::poll(&p, 1, 120000) <= 0) return env_error("the Python runtime did not start within 120 s");
  SKL_TRY(Json ready, impl->receive());
  if (!ready.value("ready", false))
    return env_error(ready.value("error", std::string("the Python runtime failed to start")),
                     "skl needs Debian's python3 with python3-numpy and python3-scipy, and a kernel with Landlock");
  impl->info = ready;
  return Runtime(std::move(impl));
}

const Json& Runtime::info() const { return m_impl->info; }

Result<std::uint64_t> Runtime::submit(const RolloutRequest& rq) {
  if (!(rq.limits.wall_sec > 0) || rq.limits.wall_sec > 24 * 3600)
    return Error{ErrorKind::invalid, "the time limit must be within (0, 86400] s", ""};
  if (rq.limits.memory_mb < 16 || rq.limits.memory_mb > (1u << 20))
    return Error{ErrorKind::invalid, "the memory limit must be within 16 MB..1 TB", ""};
  // Python source is text: bytes that are not UTF-8 are refused here, naming the file, rather
  // than sent as U+FFFD and run as something the user did not write.
  if (auto why = format::utf8_problem(rq.task.code, rq.task.file); !why.empty()) return Error{ErrorKind::invalid, why, ""};
  for (const Source& s : rq.skills)
    if (auto why = format::utf8_problem(s.code, s.file); !why.empty()) return Error{ErrorKind::invalid, why, ""};
  Impl& m = *m_impl;
  std::uint64_t id = m.next_id++;
  Json skills = Json::object();
  Impl::Pending p{rq.scene, {{rq.task.file, rq.task.code}}, rq.limits};
  for (const Source& s : rq.skills) {
    skills[s.name] = {{"file", s.file}, {"code", s.code}};
    p.sources[s.file] = s.code;
  }
  double cpu = rq.limits.cpu_sec > 0 ? rq.limits.cpu_sec : rq.limits.wall_sec;
  Json request = {{"task", {{"file", rq.task.file}, {"code", rq.task.code}}},
                  {"skills", skills},
                  {"include", rq.include},
                  {"seed", rq.seed},
                  {"output_keep", k_output_keep},
                  {"output_limit", rq.limits.output_bytes},
                  {"wall_sec", rq.limits.wall_sec},
                  {"cpu_sec", cpu},
                  {"memory_mb", rq.limits.memory_mb}};
  Json msg = {{"op", "rollout"},   {"id", id},
              {"scene", format::to_json(rq.scene)}, {"memory_mb", rq.limits.memory_mb},
              {"trajectory", rq.trajectory}, {"cache_queries", rq.cache_queries}, {"request", request}};
  if (!proto::send_message(m.sock, msg.dump(-1, ' ', false, Json::error_handler_t::replace), true))
    return env_error(std::string("cannot send to the Python runtime: ") + std::strerror(errno));
  m.pending.emplace(id, std::move(p));
  return id;
}

namespace {

Result<RolloutResult> interpret(const Json& z, const format::Scene& scene,
                                const std::map<std::string, std::string>& user_files, const Limits& limits) {
  if (z.contains("error")) return env_error("the Python runtime could not run the rollout: " + z.value("error", std::string()));
  // The simulator process's result (it runs no skill code; still validated), with the code
  // process's own account inside it under "code" (untrusted: parsed here, bounded).
  std::string text = z.value("result", std::string());
  std::string fault = z.value("fault", std::string());
  bool timed_out = z.value("timed_out", false);
  int sig = z.value("signal", 0);
  const double cpu_limit_sec = limits.cpu_sec > 0 ? limits.cpu_sec : limits.wall_sec;
  Json j = text.empty() ? Json() : Json::parse(text, nullptr, false);
  if (!j.is_object()) j = Json();
  if (j.contains("sandbox_error"))
    return env_error("cannot confine the rollout: " + j.value("sandbox_error", std::string()),
                     "skl runs skill code only under Landlock and seccomp");
  if (j.contains("setup_error"))
    return Error{ErrorKind::invalid, "cannot set up the scene: " + j.value("setup_error", std::string()), ""};
  Json code = j.contains("code") && j.at("code").is_object() ? j.at("code") : Json::object();
  Json account;  // the runner's report, when the code process sent a readable one
  std::optional<std::string> account_problem;
  if (code.contains("report") && code.at("report").is_string()) {
    const std::string& rep = code.at("report").get_ref<const std::string&>();
    if (rep.size() > link::k_max_report) account_problem = "larger than 4 MB";
    else {
      account = Json::parse(rep, nullptr, false);
      if (!account.is_object()) account_problem = "not a JSON object", account = Json();
    }
  }
  if (account.is_object() && account.contains("sandbox_error") && code.value("exit_code", 0) == 71)
    return env_error("cannot confine the rollout: " + account.value("sandbox_error", std::string()),
                     "skl runs skill code only under Landlock and seccomp");

  char buf[200];
  auto wall_limit = [&] {
    std::snprintf(buf, sizeof buf, "the code ran longer than the wall-clock limit of %g s and was stopped", limits.wall_sec);
    return CodeError{"limit", "WallTimeLimit", buf, "", 0, 0, fault_frames(fault, user_files)};
  };
  auto cpu_limit = [&] {
    std::snprintf(buf, sizeof buf, "the code used more than the CPU time limit of %g s and was stopped", cpu_limit_sec);
    return CodeError{"limit", "CpuTimeLimit", buf, "", 0, 0, fault_frames(fault, user_files)};
  };

  RolloutResult r;
  if (!j.contains("final_scene")) {
    // The simulator process itself did not finish (killed at the deadline, out of its limits,
    // or it failed): no trustworthy scene, so the scene as it was.
    r.initial_scene = scene;
    r.final_scene = scene;
    if (timed_out) r.error = wall_limit();
    else if (z.value("scratch_full", false))
      r.error = CodeError{"limit", "ScratchLimit", "the code wrote more than 256 MB into its scratch directory and was stopped", "", 0, 0, fault_frames(fault, user_files)};
    else if (z.value("result_too_large", false))
      r.error = CodeError{"limit", "ResultTooLarge", "the rollout's result was larger than 256 MB and was discarded", "", 0, 0, {}};
    else if (sig == SIGXCPU) r.error = cpu_limit();
    else if (sig == SIGKILL)
      r.error = CodeError{"limit", "SIGKILL", "the rollout was killed (SIGKILL), most likely for exceeding its memory limit", "", 0, 0, fault_frames(fault, user_files)};
    else if (j.contains("internal_error"))
      r.error = CodeError{"crash", "RuntimeError", j.value("internal_error", std::string()), "", 0, 0, {}};
    else
      r.error = CodeError{"crash", sig ? signal_name(sig) : "Exit",
                          sig ? "the simulator failed (" + signal_name(sig) + ")"
                              : "the simulator ended without a result (exit status " + std::to_string(z.value("exit_code", 0)) + ")",
                          "", 0, 0, {}};
  } else {
    Json trusted = j;
    trusted.erase("code");
    if (!trusted.contains("output")) trusted["output"] = "";  // the code's to report
    auto base = result_from_json(trusted, scene);
    if (!base) return Error{ErrorKind::environment, "the simulator sent back a malformed result: " + base.error().message, ""};
    r = std::move(*base);
    if (account.is_object()) {
      // The code's account: messages, output, the skills it loaded, and how it says it ended.
      Json merged = trusted;
      for (const char* k : {"messages", "output", "output_chars", "skills", "error"})
        if (account.contains(k)) merged[k] = account.at(k);
      auto with = result_from_json(merged, scene);
      if (with) r = std::move(*with);
      else account_problem = with.error().message;
      if (account.contains("internal_error") && !r.error)
        r.error = CodeError{"crash", "RuntimeError", account.value("internal_error", std::string()), "", 0, 0, {}};
    }
    // What the simulator process saw of the code's end outranks what the code says of it.
    int code_sig = code.value("signal", 0), code_exit = code.value("exit_code", 0);
    double code_cpu_ms = std::max(code.value("cpu_ms", 0.0), code.value("report_cpu_ms", 0.0));
    // /proc/<pid>/stat counts CPU time in clock ticks, RLIMIT_CPU on the exact runtime: SIGXCPU at
    // 2 s can read 1.99 s there.
    constexpr double k_stat_tick_ms = 10;
    double code_ms = code.value("report_ms", -1.0) >= 0 ? code.value("report_ms", 0.0) : code.value("wall_ms", 0.0);
    bool limit_reported = r.error && r.error->kind == "limit";
    if (code.value("timed_out", false) || timed_out) {
      if (!limit_reported || r.error->type != "WallTimeLimit") r.error = wall_limit();
    } else if (z.value("scratch_full", false)) {
      r.error = CodeError{"limit", "ScratchLimit", "the code wrote more than 256 MB into its scratch directory and was stopped", "", 0, 0, fault_frames(fault, user_files)};
    } else if (code.value("report_too_large", false)) {
      r.error = CodeError{"limit", "ResultTooLarge", "the code's report (messages, output, error) was larger than 4 MB and was discarded", "", 0, 0, {}};
    } else if (code.value("protocol_error", false)) {
      r.error = CodeError{"crash", "ProtocolError", "the code sent the simulator something that is not a primitive call and was stopped", "", 0, 0, {}};
    } else if (code_sig) {
      CodeError e;
      e.type = signal_name(code_sig);
      if (code_sig == SIGXCPU || (code_sig == SIGKILL && code_cpu_ms >= 1000 * cpu_limit_sec)) {
        e = cpu_limit();
      } else if (code_sig == SIGKILL) {
        e.kind = "limit";
        e.message = "the code was killed (SIGKILL), most likely for exceeding its memory limit";
      } else if (code_sig == SIGSYS) {
        e.kind = "crash";
        e.message = "the code made a system call of another ABI (x32 or i386), which skl does not allow, and was stopped (SIGSYS)";
      } else {
        e.kind = "crash";
        e.message = "the code crashed the interpreter (" + e.type + ")";
      }
      if (e.frames.empty()) e.frames = fault_frames(fault, user_files);
      r.error = e;
    } else if (code_cpu_ms >= 1000 * cpu_limit_sec - k_stat_tick_ms * 2 && !limit_reported) {
      r.error = cpu_limit();  // SIGXCPU came, and the code's own handler turned it into something else
    } else if (code_ms >= 1000 * limits.wall_sec && limits.wall_sec > 0 && !limit_reported) {
      r.error = wall_limit();  // the alarm came, and the code's own handler turned it into something else
    } else if (!code.value("started", true)) {
      r.error = CodeError{"crash", "RuntimeError", "the code process ended before its rollout began", "", 0, 0, {}};
    } else if (account_problem) {
      r.error = CodeError{"crash", "MalformedResult", "the code's report was malformed (" + *account_problem + ")", "", 0, 0, {}};
    } else if (!account.is_object()) {
      r.error = CodeError{"exit", "Exit", "the code ended the process (exit status " + std::to_string(code_exit) + ") before the rollout finished", "", 0, 0, fault_frames(fault, user_files)};
    }
  }
  if (r.phases_ms.count("end_abs")) {
    r.phases_ms["exit"] = std::max(0.0, z.value("reaped_abs_ms", 0.0) - r.phases_ms["end_abs"]);
    r.phases_ms.erase("end_abs");
  }
  // An error built from the fault handler's stack is located at its innermost user frame.
  if (r.error && r.error->file.empty() && !r.error->frames.empty())
    r.error->file = r.error->frames.back().file, r.error->line = r.error->frames.back().line;
  r.wall_ms = z.value("wall_ms", 0.0);
  // Answered before the child was reaped: its own figures (the simulator process's and its code
  // process's; informational).
  r.cpu_ms = z.contains("cpu_ms") ? z.value("cpu_ms", 0.0) : j.value("self_cpu_ms", 0.0);
  r.max_rss_kb = z.contains("max_rss_kb") ? z.value("max_rss_kb", 0ll) : j.value("self_max_rss_kb", 0ll);
  return r;
}

}  // namespace

Result<std::pair<std::uint64_t, RolloutResult>> Runtime::wait() {
  SKL_TRY(auto done, wait_each());
  if (!done.second) return done.second.error();
  return std::pair<std::uint64_t, RolloutResult>{done.first, std::move(*done.second)};
}

Result<std::pair<std::uint64_t, Result<RolloutResult>>> Runtime::wait_each(const std::atomic<bool>* cancel) {
  Impl& m = *m_impl;
  if (m.pending.empty()) return Error{ErrorKind::invalid, "no rollout is running", ""};
  Json z;
  if (!m.parked.empty()) {
    // Any parked rollout answer.
    for (auto it = m.parked.begin(); it != m.parked.end(); ++it)
      if (m.pending.count(it->first)) {
        z = std::move(it->second);
        m.parked.erase(it);
        break;
      }
  }
  while (z.is_null()) {
    SKL_TRY(Json j, m.receive(cancel));
    std::uint64_t id = j.value("id", 0ull);
    if (m.pending.count(id)) z = std::move(j);
    else m.parked[id] = std::move(j);
  }
  std::uint64_t id = z.value("id", 0ull);
  auto node = m.pending.extract(id);
  return std::pair<std::uint64_t, Result<RolloutResult>>{
      id, interpret(z, node.mapped().scene, node.mapped().sources, node.mapped().limits)};
}

Result<RolloutResult> Runtime::run(const RolloutRequest& rq, const std::atomic<bool>* cancel) {
  SKL_TRY(std::uint64_t id, submit(rq));
  Impl& m = *m_impl;
  SKL_TRY(Json z, m.receive_for(id, cancel));
  auto node = m.pending.extract(id);
  return interpret(z, node.mapped().scene, node.mapped().sources, node.mapped().limits);
}

Result<Json> Runtime::parse(const std::string& what, const std::string& code, const std::string& arg) {
  if (code.size() > (4u << 20)) return Error{ErrorKind::invalid, "the code is larger than 4 MB", ""};
  Impl& m = *m_impl;
  std::uint64_t id = m.next_id++;
  Json msg = {{"op", "parse"}, {"id", id}, {"what", what}, {"code", code}, {"arg", arg}};
  if (!proto::send_message(m.sock, msg.dump(-1, ' ', false, Json::error_handler_t::replace), true))
    return env_error(std::string("cannot send to the Python runtime: ") + std::strerror(errno));
  SKL_TRY(Json z, m.receive_for(id));
  if (z.contains("error")) return Error{ErrorKind::failed, z.value("error", std::string()), ""};
  return z.value("result", Json::object());
}

Result<Json> Runtime::unpickle(const std::string& kind, const std::string& bytes) {
  if (bytes.size() > (64u << 20)) return Error{ErrorKind::invalid, "the pickle is larger than 64 MB", ""};
  static const char* digits = "0123456789abcdef";
  std::string hex;
  hex.reserve(2 * bytes.size());
  for (unsigned char c : bytes) hex.push_back(digits[c >> 4]), hex.push_back(digits[c & 15]);
  Impl& m = *m_impl;
  std::uint64_t id = m.next_id++;
  Json msg = {{"op", "unpickle"}, {"id", id}, {"kind", kind}, {"data", std::move(hex)}};
  if (!proto::send_message(m.sock, msg.dump(), true))
    return env_error(std::string("cannot send to the Python runtime: ") + std::strerror(errno));
  SKL_TRY(Json z, m.receive_for(id));
  if (z.contains("error"))
    return Error{z.value("environment", false) ? ErrorKind::environment : ErrorKind::invalid, z.value("error", std::string()),
                 ""};
  return z.value("result", Json::object());
}

}  // namespace skl::runtime
