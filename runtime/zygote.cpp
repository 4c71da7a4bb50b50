// skl-runtime: the zygote. Started by skl (runtime.cpp) with a socket on the fd given by --fd.
// It initialises an isolated Python interpreter once, imports numpy, scipy and PIL, builds the
// seccomp program, says it is ready, then serves requests: "rollout" forks a confined child per
// request (several may run at once), "parse" answers with Python's ast directly. Each child
// runs one rollout and writes its result to its pipe; the zygote enforces the wall clock, reaps
// it, and relays what came back, unparsed, to skl, which validates it (the channel is untrusted).
#include <Python.h>
#include <fcntl.h>
#include <poll.h>
#include <pybind11/embed.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <sys/syscall.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <map>
#include <string>

#include "repo_format/json_io.h"
#include "repo_format/records.h"
#include "runtime/bindings.h"
#include "runtime/protocol.h"
#include "runtime/python_sources.h"
#include "runtime/sandbox.h"
#include "sim/world.h"

namespace py = pybind11;
using skl::format::Json;

namespace skl::runtime {
namespace {

constexpr size_t k_max_result = 256u << 20;  // a child writing more is stopped
constexpr size_t k_max_fault = 64u << 10;
constexpr double k_kill_grace_sec = 1.5;     // past the wall limit the child's own alarm had its chance

using Clock = std::chrono::steady_clock;

[[noreturn]] void die(const std::string& msg) {
  std::fprintf(stderr, "skl-runtime: %s\n", msg.c_str());
  std::_Exit(70);
}

// ---- the interpreter ---------------------------------------------------------------------------

void load_embedded_modules() {
  py::module_ sys = py::module_::import("sys");
  py::module_ types = py::module_::import("types");
  py::dict modules = sys.attr("modules");
  py::object builtins = py::module_::import("builtins");
  for (const EmbeddedSource& s : embedded_python_sources()) {
    py::object mod = types.attr("ModuleType")(s.module);
    mod.attr("__file__") = std::string("<skl>/") + s.file;
    if (s.package) mod.attr("__path__") = py::list();
    modules[py::str(s.module)] = mod;
    py::object code = builtins.attr("compile")(py::str(s.source), std::string("<skl>/") + s.file, "exec");
    builtins.attr("exec")(code, mod.attr("__dict__"));
    // A submodule is also an attribute of its package (import utils.core_types).
    std::string name = s.module;
    if (auto dot = name.rfind('.'); dot != std::string::npos)
      py::setattr(modules[py::str(name.substr(0, dot))], py::str(name.substr(dot + 1)), mod);
  }
}

Json preload() {
  // Everything skill code may import is imported here once: children inherit it by fork (and a
  // module first imported under Landlock would need /usr reads, which are allowed but slow).
  const char* modules[] = {"numpy", "scipy.spatial.transform", "math", "itertools", "functools", "collections",
                           "random", "copy", "typing", "dataclasses", "re", "string", "statistics", "enum", "abc",
                           "operator", "PIL.Image", "PIL.ImageDraw", "PIL.ImageFont", "faulthandler", "difflib",
                           "traceback", "linecache", "json"};
  Json loaded = Json::array();
  for (const char* m : modules) {
    try {
      py::module_::import(m);
      loaded.push_back(m);
    } catch (py::error_already_set& e) {
      if (std::string(m).rfind("PIL", 0) == 0) continue;  // optional
      die(std::string("cannot import ") + m + ": " + e.what());
    }
  }
  return loaded;
}

// ---- Python values to JSON, strictly (the runner's dict is built by the code's process) ------

Json to_json(py::handle h, int depth = 0) {
  if (depth > 32) return "<too deep>";
  if (h.is_none()) return nullptr;
  if (py::isinstance<py::bool_>(h)) return h.cast<bool>();
  if (py::isinstance<py::int_>(h)) {
    try {
      return h.cast<long long>();
    } catch (py::cast_error&) {
      return 0;
    }
  }
  if (py::isinstance<py::float_>(h)) {
    double d = h.cast<double>();
    return std::isfinite(d) ? Json(d) : Json(nullptr);
  }
  if (py::isinstance<py::str>(h)) {
    // Lone surrogates cannot be encoded: replace them rather than fail the whole result.
    py::object b = py::reinterpret_steal<py::object>(PyUnicode_AsEncodedString(h.ptr(), "utf-8", "replace"));
    if (!b) {
      PyErr_Clear();
      return "<unencodable>";
    }
    return std::string(PyBytes_AsString(b.ptr()), static_cast<size_t>(PyBytes_Size(b.ptr())));
  }
  if (py::isinstance<py::list>(h) || py::isinstance<py::tuple>(h)) {
    Json a = Json::array();
    for (py::handle x : h) a.push_back(to_json(x, depth + 1));
    return a;
  }
  if (py::isinstance<py::dict>(h)) {
    Json o = Json::object();
    for (auto kv : py::reinterpret_borrow<py::dict>(h))
      if (py::isinstance<py::str>(kv.first)) o[kv.first.cast<std::string>()] = to_json(kv.second, depth + 1);
    return o;
  }
  return "<" + std::string(Py_TYPE(h.ptr())->tp_name) + ">";
}

py::object from_json(const Json& j) {
  return py::module_::import("json").attr("loads")(j.dump());
}

// ---- one rollout, in the child -----------------------------------------------------------------

struct Request {
  std::uint64_t id = 0;
  Json body;
  format::Scene scene;
  double wall_sec = 120, cpu_sec = 120;
  std::uint64_t memory_mb = 2048;
  bool trajectory = false;
};

Json trajectory_json(const sim::Trajectory& t) {
  Json frames = Json::array();
  for (const auto& f : t.frames) {
    Json objects = Json::array();
    for (const auto& X : f.objects) objects.push_back({X.p.x, X.p.y, X.p.z, X.q.x, X.q.y, X.q.z, X.q.w});
    Json joints = Json::array();
    for (double q : f.joints) joints.push_back(q);
    frames.push_back({{"t", f.t},
                      {"objects", objects},
                      {"tool", {f.tool.p.x, f.tool.p.y, f.tool.p.z, f.tool.q.x, f.tool.q.y, f.tool.q.z, f.tool.q.w}},
                      {"joints", joints},
                      {"held", f.held},
                      {"suction", f.suction}});
  }
  return {{"ids", t.ids}, {"frames", frames}};
}

[[noreturn]] void finish(const Json& j, int code) {
  std::string text = j.dump(-1, ' ', false, Json::error_handler_t::replace);
  proto::write_all(3, text.data(), text.size());
  std::_Exit(code);
}

[[noreturn]] void run_child(const Request& rq, const sandbox::Prepared& prepared, const std::string& scratch,
                            std::uint64_t base_vsize) {
  sandbox::ChildLimits limits;
  limits.address_space_bytes = base_vsize + rq.memory_mb * (1ull << 20);
  limits.cpu_sec = rq.cpu_sec;
  if (auto err = sandbox::confine(prepared, scratch, limits); !err.empty())
    finish({{"sandbox_error", err}}, 71);

  auto world = sim::World::create(rq.scene);
  if (!world) finish({{"setup_error", world.error().message}}, 72);
  set_current_world(&*world);
  Json out;
  try {
    py::module_::import("faulthandler").attr("enable")(4, false);
    py::object result = py::module_::import("skl_runner").attr("run")(from_json(rq.body));
    out = to_json(result);
  } catch (py::error_already_set& e) {
    out = {{"internal_error", std::string("the runner failed: ") + e.what()}};
  } catch (std::exception& e) {
    out = {{"internal_error", std::string("the runner failed: ") + e.what()}};
  }
  // The code may have left suction on with an object held: what it holds is part of the scene.
  out["final_scene"] = format::to_json(world->scene());
  out["warnings"] = world->warnings();
  out["sim_time"] = world->time();
  if (rq.trajectory) out["trajectory"] = trajectory_json(world->trajectory());
  finish(out, 0);
}

// ---- the zygote's loop -------------------------------------------------------------------------

struct Child {
  std::uint64_t id = 0;
  pid_t pid = -1;
  int result_fd = -1, fault_fd = -1;
  std::string result, fault;
  bool result_eof = false, fault_eof = false, timed_out = false, too_large = false, killed = false;
  Clock::time_point start, deadline;
  std::string scratch;
};

std::uint64_t current_vsize() {
  FILE* f = std::fopen("/proc/self/statm", "r");
  unsigned long pages = 0;
  if (f) {
    if (std::fscanf(f, "%lu", &pages) != 1) pages = 0;
    std::fclose(f);
  }
  return static_cast<std::uint64_t>(pages) * static_cast<std::uint64_t>(sysconf(_SC_PAGESIZE));
}

void drain(int& fd, std::string& buf, bool& eof, size_t cap, bool* too_large) {
  char chunk[65536];
  for (;;) {
    ssize_t r = ::read(fd, chunk, sizeof chunk);
    if (r > 0) {
      if (buf.size() < cap) buf.append(chunk, std::min(static_cast<size_t>(r), cap - buf.size()));
      else if (too_large) *too_large = true;
      continue;
    }
    if (r < 0 && errno == EINTR) continue;
    if (r < 0 && errno == EAGAIN) return;
    eof = true;
    ::close(fd);
    fd = -1;
    return;
  }
}

class Zygote {
 public:
  Zygote(int sock, sandbox::Prepared prepared, std::string scratch_parent)
      : m_sock(sock), m_prepared(std::move(prepared)), m_scratch_parent(std::move(scratch_parent)),
        m_base_vsize(current_vsize()) {}

  void loop() {
    for (;;) {
      std::vector<pollfd> fds;
      fds.push_back({m_sock, POLLIN, 0});
      for (auto& [pid, c] : m_children) {
        if (c.result_fd >= 0) fds.push_back({c.result_fd, POLLIN, 0});
        if (c.fault_fd >= 0) fds.push_back({c.fault_fd, POLLIN, 0});
      }
      int timeout = m_children.empty() ? -1 : 5;
      int n = ::poll(fds.data(), fds.size(), timeout);
      if (n < 0 && errno != EINTR) die(std::string("poll: ") + std::strerror(errno));
      for (auto& [pid, c] : m_children) {
        if (c.result_fd >= 0) drain(c.result_fd, c.result, c.result_eof, k_max_result, &c.too_large);
        if (c.fault_fd >= 0) drain(c.fault_fd, c.fault, c.fault_eof, k_max_fault, nullptr);
        if ((c.too_large || Clock::now() > c.deadline) && !c.killed) {
          if (!c.too_large) c.timed_out = true;
          c.killed = true;
          ::kill(-c.pid, SIGKILL);
          ::kill(c.pid, SIGKILL);
        }
      }
      reap();
      if (n > 0 && (fds[0].revents & (POLLIN | POLLHUP | POLLERR))) {
        std::string msg;
        if (!proto::recv_message(m_sock, msg)) shutdown_and_exit();
        handle(msg);
      }
    }
  }

 private:
  void respond(const Json& j) {
    if (!proto::send_message(m_sock, j.dump(-1, ' ', false, Json::error_handler_t::replace))) shutdown_and_exit();
  }

  [[noreturn]] void shutdown_and_exit() {
    for (auto& [pid, c] : m_children) ::kill(-pid, SIGKILL), ::kill(pid, SIGKILL);
    for (auto& [pid, c] : m_children) {
      ::waitpid(pid, nullptr, 0);
      std::error_code ec;
      std::filesystem::remove_all(c.scratch, ec);
    }
    std::_Exit(0);
  }

  void handle(const std::string& text) {
    Json j = Json::parse(text, nullptr, false);
    if (j.is_discarded() || !j.is_object()) return respond({{"error", "bad request"}});
    std::uint64_t id = j.value("id", 0ull);
    std::string op = j.value("op", "");
    try {
      if (op == "rollout") return start_rollout(id, j);
      if (op == "parse") return parse(id, j);
      if (op == "shutdown") shutdown_and_exit();
    } catch (std::exception& e) {
      return respond({{"id", id}, {"error", e.what()}});
    }
    respond({{"id", id}, {"error", "unknown op '" + op + "'"}});
  }

  void parse(std::uint64_t id, const Json& j) {
    std::string what = j.at("what").get<std::string>();
    if (what != "split" && what != "header" && what != "calls" && what != "check")
      return respond({{"id", id}, {"error", "unknown parse helper '" + what + "'"}});
    py::object helpers = py::module_::import("skl_parsing");
    py::object r;
    std::string code = j.at("code").get<std::string>(), arg = j.value("arg", "");
    try {
      r = what == "split" ? helpers.attr("split")(code, arg) : helpers.attr(what.c_str())(code);
    } catch (py::error_already_set& e) {
      return respond({{"id", id}, {"error", std::string("parse helper failed: ") + e.what()}});
    }
    respond({{"id", id}, {"result", to_json(r)}});
  }

  void start_rollout(std::uint64_t id, const Json& j) {
    Request rq;
    rq.id = id;
    rq.body = j.at("request");
    auto scene = format::scene_from_json(j.at("scene"), "the rollout's scene");
    if (!scene) return respond({{"id", id}, {"error", scene.error().message}});
    rq.scene = std::move(*scene);
    rq.wall_sec = rq.body.value("wall_sec", 120.0);
    rq.cpu_sec = rq.body.value("cpu_sec", rq.wall_sec);
    rq.memory_mb = j.value("memory_mb", 2048ull);
    rq.trajectory = j.value("trajectory", false);

    std::string tmpl = m_scratch_parent + "/skl-rollout-XXXXXX";
    if (!::mkdtemp(tmpl.data())) return respond({{"id", id}, {"error", "cannot create a scratch directory in " + m_scratch_parent + ": " + std::strerror(errno)}});
    int rp[2], fp[2];
    if (::pipe2(rp, O_CLOEXEC) != 0) return respond({{"id", id}, {"error", std::string("pipe: ") + std::strerror(errno)}});
    if (::pipe2(fp, O_CLOEXEC) != 0) {
      ::close(rp[0]), ::close(rp[1]);
      return respond({{"id", id}, {"error", std::string("pipe: ") + std::strerror(errno)}});
    }
    std::fflush(nullptr);
    PyOS_BeforeFork();
    pid_t parent = ::getpid();
    pid_t pid = ::fork();
    if (pid == 0) {
      PyOS_AfterFork_Child();
      ::prctl(PR_SET_PDEATHSIG, SIGKILL);
      if (::getppid() != parent) std::_Exit(73);
      ::setpgid(0, 0);
      int devnull = ::open("/dev/null", O_RDWR);
      ::dup2(devnull, 0), ::dup2(devnull, 1), ::dup2(devnull, 2);
      ::dup2(rp[1], 3), ::dup2(fp[1], 4);
      ::syscall(SYS_close_range, 5u, ~0u, 0u);
      if (::chdir(tmpl.c_str()) != 0) std::_Exit(74);
      run_child(rq, m_prepared, tmpl, m_base_vsize);
    }
    PyOS_AfterFork_Parent();
    ::close(rp[1]), ::close(fp[1]);
    if (pid < 0) {
      ::close(rp[0]), ::close(fp[0]);
      std::error_code ec;
      std::filesystem::remove_all(tmpl, ec);
      return respond({{"id", id}, {"error", std::string("fork: ") + std::strerror(errno)}});
    }
    ::setpgid(pid, pid);  // also from this side, so the kill below cannot race the child's own
    Child c;
    c.id = id;
    c.pid = pid;
    c.result_fd = rp[0];
    c.fault_fd = fp[0];
    ::fcntl(c.result_fd, F_SETFL, O_NONBLOCK);
    ::fcntl(c.fault_fd, F_SETFL, O_NONBLOCK);
    c.start = Clock::now();
    c.deadline = c.start + std::chrono::microseconds(static_cast<long long>((rq.wall_sec + k_kill_grace_sec) * 1e6));
    c.scratch = tmpl;
    m_children.emplace(pid, std::move(c));
  }

  void reap() {
    for (;;) {
      int status = 0;
      rusage ru{};
      pid_t pid = ::wait4(-1, &status, WNOHANG, &ru);
      if (pid <= 0) return;
      auto it = m_children.find(pid);
      if (it == m_children.end()) continue;
      Child& c = it->second;
      // Its pipes have no other writer: read what is left.
      while (c.result_fd >= 0) drain(c.result_fd, c.result, c.result_eof, k_max_result, &c.too_large);
      while (c.fault_fd >= 0) drain(c.fault_fd, c.fault, c.fault_eof, k_max_fault, nullptr);
      double wall_ms = std::chrono::duration<double, std::milli>(Clock::now() - c.start).count();
      double cpu_ms = (ru.ru_utime.tv_sec + ru.ru_stime.tv_sec) * 1e3 + (ru.ru_utime.tv_usec + ru.ru_stime.tv_usec) / 1e3;
      Json r = {{"id", c.id},          {"result", c.result},          {"fault", c.fault},
                {"timed_out", c.timed_out}, {"result_too_large", c.too_large}, {"wall_ms", wall_ms},
                {"cpu_ms", cpu_ms},     {"max_rss_kb", ru.ru_maxrss}};
      if (WIFEXITED(status)) r["exit_code"] = WEXITSTATUS(status);
      if (WIFSIGNALED(status)) r["signal"] = WTERMSIG(status);
      std::error_code ec;
      std::filesystem::remove_all(c.scratch, ec);
      m_children.erase(it);
      respond(r);
    }
  }

  int m_sock;
  sandbox::Prepared m_prepared;
  std::string m_scratch_parent;
  std::uint64_t m_base_vsize;
  std::map<pid_t, Child> m_children;
};

}  // namespace
}  // namespace skl::runtime

int main(int argc, char** argv) {
  using namespace skl::runtime;
  int sock = -1;
  std::string scratch_parent = "/tmp";
  for (int i = 1; i + 1 < argc; i += 2) {
    std::string a = argv[i];
    if (a == "--fd") sock = std::atoi(argv[i + 1]);
    else if (a == "--scratch") scratch_parent = argv[i + 1];
  }
  if (sock < 0) {
    std::fprintf(stderr, "usage: skl-runtime --fd N [--scratch DIR]\n  started by skl; not meant to be run by hand\n");
    return 2;
  }
  ::prctl(PR_SET_PDEATHSIG, SIGKILL);
  ::signal(SIGPIPE, SIG_IGN);
  // Reference BLAS starts no threads; OpenBLAS or OpenMP would, and a thread busy at fork hangs.
  ::setenv("OPENBLAS_NUM_THREADS", "1", 1);
  ::setenv("OMP_NUM_THREADS", "1", 1);

  PyConfig config;
  PyConfig_InitIsolatedConfig(&config);
  config.use_hash_seed = 1;  // set and dict orders of strings are the same in every rollout
  config.hash_seed = 0;
  config.install_signal_handlers = 0;
  config.buffered_stdio = 0;
  PyConfig_SetString(&config, &config.program_name, L"/usr/bin/python3");
  Json ready;
  try {
    py::scoped_interpreter interp(&config, 0, nullptr, false);
    PyConfig_Clear(&config);
    // Debian's numpy and scipy live in dist-packages, which isolated mode may leave out.
    py::module_ sys = py::module_::import("sys");
    py::list path = sys.attr("path");
    bool has = false;
    for (py::handle p : path) has = has || p.cast<std::string>() == "/usr/lib/python3/dist-packages";
    if (!has) path.append("/usr/lib/python3/dist-packages");
    Json loaded = preload();
    load_embedded_modules();
    sandbox::Prepared prepared;
    if (auto err = sandbox::prepare(prepared); !err.empty()) {
      proto::send_message(sock, Json({{"ready", false}, {"error", "cannot prepare the sandbox: " + err}}).dump());
      return 1;
    }
    if (prepared.landlock_abi < 1) {
      proto::send_message(sock, Json({{"ready", false}, {"error", "the kernel has no Landlock: skl cannot confine skill code"}}).dump());
      return 1;
    }
    ready = {{"ready", true},
             {"python", py::str(sys.attr("version")).cast<std::string>()},
             {"numpy", py::module_::import("numpy").attr("__version__").cast<std::string>()},
             {"landlock_abi", prepared.landlock_abi},
             {"modules", loaded}};
    if (!proto::send_message(sock, ready.dump())) return 1;
    Zygote(sock, std::move(prepared), scratch_parent).loop();
  } catch (py::error_already_set& e) {
    proto::send_message(sock, Json({{"ready", false}, {"error", std::string("Python failed to start: ") + e.what()}}).dump());
    return 1;
  }
  return 0;
}
