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
#include <sys/file.h>
#include <sys/prctl.h>
#include <sys/resource.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/syscall.h>
#include <sys/un.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <initializer_list>
#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <map>
#include <optional>
#include <string>

#include "repo_format/json_io.h"
#include "repo_format/records.h"
#include "runtime/bindings.h"
#include "runtime/protocol.h"
#include "runtime/python_sources.h"
#include "runtime/sandbox.h"
#include "runtime/world_link.h"
#include "sim/world.h"

namespace py = pybind11;
using skl::format::Json;

namespace skl::runtime {
namespace {

constexpr size_t k_max_result = 256u << 20;  // a child writing more is stopped
constexpr size_t k_max_fault = 64u << 10;
constexpr std::uintmax_t k_max_scratch = 256u << 20;  // all files of a rollout's scratch directory
constexpr double k_kill_grace_sec = 2.5;  // past the wall limit: the runner's alarm (0 s), the simulator process's SIGABRT (0.5 s) and SIGKILL (1 s) came first

using Clock = std::chrono::steady_clock;

[[noreturn]] void die(const std::string& msg) {
  std::fprintf(stderr, "skl-runtime: %s\n", msg.c_str());
  std::_Exit(70);
}

// ---- the interpreter ---------------------------------------------------------------------------

}  // namespace

std::string module_of(std::string_view file) {
  std::string m(file);
  if (m == "__init__.py") return "";
  if (is_package(m)) m.resize(m.size() - std::string_view("/__init__.py").size());
  else if (m.size() > 3 && m.compare(m.size() - 3, 3, ".py") == 0) m.resize(m.size() - 3);
  for (char& c : m)
    if (c == '/') c = '.';
  return m;
}

namespace {

void load_embedded_modules() {
  py::module_ sys = py::module_::import("sys");
  py::module_ types = py::module_::import("types");
  py::dict modules = sys.attr("modules");
  py::object builtins = py::module_::import("builtins");
  for (const EmbeddedSource& s : embedded_python_sources()) {
    const std::string name = module_of(s.file);
    const std::string file = "<skl>/" + std::string(s.file);
    py::object mod = types.attr("ModuleType")(name);
    mod.attr("__file__") = file;
    if (is_package(s.file)) mod.attr("__path__") = py::list();
    modules[py::str(name)] = mod;
    py::object code = builtins.attr("compile")(py::str(std::string(s.source)), file, "exec");
    builtins.attr("exec")(code, mod.attr("__dict__"));
    // A submodule is also an attribute of its package (import utils.core_types).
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
  bool cache_queries = true;
  double waited_ms = 0, warm_up_ms = 0;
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

[[noreturn]] void finish(Json j, int code) {
  // The process's own account of its cost (reaping comes later: the answer does not wait for it).
  // With the code process's, which this process has reaped.
  rusage ru{}, rc{};
  if (::getrusage(RUSAGE_SELF, &ru) == 0 && ::getrusage(RUSAGE_CHILDREN, &rc) == 0) {
    j["self_cpu_ms"] = (ru.ru_utime.tv_sec + ru.ru_stime.tv_sec + rc.ru_utime.tv_sec + rc.ru_stime.tv_sec) * 1e3 +
                       (ru.ru_utime.tv_usec + ru.ru_stime.tv_usec + rc.ru_utime.tv_usec + rc.ru_stime.tv_usec) / 1e3;
    j["self_max_rss_kb"] = std::max(ru.ru_maxrss, rc.ru_maxrss);
  }
  std::string text = j.dump(-1, ' ', false, Json::error_handler_t::replace);
  proto::write_all(3, text.data(), text.size());
  // Closing the pipes before exiting lets the zygote answer now: tearing down this process's
  // copy of the interpreter's address space takes longer than the rollout itself.
  ::close(3), ::close(4);
  std::_Exit(code);
}

// ---- the code process (untrusted once confined) -------------------------------------------------

// The pages a rollout touches, copied before the request comes: a throw-away run of the runner,
// its calls answered by the simulator process on an empty world (its effects stay in this
// process, which then runs exactly one rollout).
void warm_up() {
  try {
    Json body = {{"task", {{"file", "<warm-up>"}, {"code", "x = [get_objects(), Point3D(0, 0, 0), np.zeros(3), get_end_effector_pose()]\n"}}},
                 {"skills", Json::object()}, {"wall_sec", 0}, {"seed", 0}};
    py::object run = py::module_::import("skl_runner").attr("run");
    py::object json_loads = py::module_::import("json").attr("loads");
    run(json_loads(body.dump()));
  } catch (std::exception&) {
  }
}

double now_ms() {
  return std::chrono::duration<double, std::milli>(Clock::now().time_since_epoch()).count();
}

// The code process: warms up, says it is ready, gets its rollout from the simulator process,
// confines itself and runs the code. What it reports (messages, output, the code's error) is the
// code's own account and is treated as such; the world and the result are not its to write.
[[noreturn]] void code_process_main(int link_fd, const sandbox::Prepared& prepared, const std::string& scratch,
                                    std::uint64_t base_vsize) {
  set_current_link(link_fd);
  warm_up();
  link::Client client(link_fd);
  link::Call ready{};
  ready.op = link::Op::ready;
  Json go;
  try {
    link::Reply r = client.call(ready);
    if (r.robot_error) std::_Exit(0);
    go = Json::parse(r.text);
  } catch (std::exception&) {
    std::_Exit(0);  // the simulator process is gone: nothing to run
  }
  set_current_link(link_fd, go.value("cache_queries", true));
  // A write past the file-size limit fails with EFBIG instead of killing the process.
  ::signal(SIGXFSZ, SIG_IGN);
  sandbox::ChildLimits limits;
  limits.address_space_bytes = base_vsize + go.value("memory_mb", 2048ull) * (1ull << 20);
  limits.cpu_sec = go.value("cpu_sec", 120.0);
  if (auto err = sandbox::confine(prepared, scratch, limits, /*scope_signals=*/true); !err.empty()) {
    try {
      client.send_report(Json({{"sandbox_error", err}}).dump());
    } catch (std::exception&) {
    }
    std::_Exit(71);
  }
  Json out;
  try {
    py::module_::import("faulthandler").attr("enable")(4, false);
    py::object result = py::module_::import("skl_runner").attr("run")(from_json(go.at("body")));
    out = to_json(result);
  } catch (py::error_already_set& e) {
    out = {{"internal_error", std::string("the runner failed: ") + e.what()}};
  } catch (std::exception& e) {
    out = {{"internal_error", std::string("the runner failed: ") + e.what()}};
  }
  std::string report;
  try {
    report = out.dump(-1, ' ', false, Json::error_handler_t::replace);
  } catch (std::exception&) {
  }
  if (report.empty() || report.size() > link::k_max_report)
    report = Json({{"error", {{"kind", "limit"}, {"type", "ResultTooLarge"}, {"message", "the code's report was larger than 4 MB and was dropped"}}}}).dump();
  try {
    client.send_report(report);
  } catch (std::exception&) {
  }
  // Closed before exiting: the simulator process and the zygote answer now, not after the
  // kernel has torn down this copy of the interpreter (which happens before it closes files).
  ::close(link_fd), ::close(4);
  std::_Exit(0);
}

// ---- the simulator process (trusted) ------------------------------------------------------------

struct CodeExit {
  int status = 0;
  rusage ru{};
  bool reaped = false;
};

// Waits for the code process to end: until `give_up_sec` have passed, then kills it (or, with
// `kill` false, leaves it unreaped).
CodeExit reap_code(pid_t pid, double give_up_sec, bool kill = true) {
  CodeExit e;
  auto until = Clock::now() + std::chrono::microseconds(static_cast<long long>(give_up_sec * 1e6));
  for (;;) {
    pid_t r = ::wait4(pid, &e.status, WNOHANG, &e.ru);
    if (r == pid) return e.reaped = true, e;
    if (r < 0 && errno != EINTR) return e;
    if (Clock::now() >= until) break;
    ::usleep(100);
  }
  if (!kill) return e;
  ::kill(pid, SIGKILL);
  while (::wait4(pid, &e.status, 0, &e.ru) < 0 && errno == EINTR) {
  }
  e.reaped = true;
  return e;
}

double cpu_ms_of(const rusage& ru) {
  return (ru.ru_utime.tv_sec + ru.ru_stime.tv_sec) * 1e3 + (ru.ru_utime.tv_usec + ru.ru_stime.tv_usec) / 1e3;
}

// Runs the rollout `rq` whose code process `code_pid` is waiting (warm) on `link_fd`: builds the
// world, hands the code its rollout, confines itself, answers the code's calls, and writes the
// result: the world's final state, and the code's report and exit as the code's account.
[[noreturn]] void run_rollout(const Request& rq, const sandbox::Prepared& prepared, const std::string& scratch,
                              std::uint64_t base_vsize, double start_ms, pid_t code_pid, int link_fd, bool code_ready,
                              int code_stat_fd) {
  auto abandon = [&](Json j, int code) {
    if (code_pid > 0) ::kill(code_pid, SIGKILL), ::waitpid(code_pid, nullptr, 0);
    finish(std::move(j), code);
  };
  double t0 = now_ms();
  auto world = sim::World::create(rq.scene);
  double t1 = now_ms();
  if (!world) abandon({{"setup_error", world.error().message}}, 72);
  Json go = {{"body", rq.body}, {"memory_mb", rq.memory_mb}, {"cpu_sec", rq.cpu_sec}, {"cache_queries", rq.cache_queries}};
  // The code's wall-clock alarm starts when it reads this: so do the simulator process's deadlines
  // and its measure of the code's time (a limit the code's own handler swallowed is recognised by
  // it having run that long).
  auto handed_at = std::chrono::steady_clock::now();
  bool handed = code_ready && link::answer_ready(link_fd, go.dump(-1, ' ', false, Json::error_handler_t::replace));
  // This process runs no Python, but it reads what the code sends: confined too, with room for
  // the world. It may signal its code process (no signal scope), nothing else.
  ::signal(SIGXFSZ, SIG_IGN);
  sandbox::ChildLimits limits;
  limits.address_space_bytes = base_vsize + (std::max<std::uint64_t>(rq.memory_mb, 1024) + 1024) * (1ull << 20);
  limits.cpu_sec = rq.cpu_sec + 5;  // the code's own CPU limit is the code process's
  if (auto err = sandbox::confine(prepared, scratch, limits, /*scope_signals=*/false); !err.empty())
    abandon({{"sandbox_error", err}}, 71);
  double t2 = now_ms();
  link::ServeOptions so;
  so.code_pid = code_pid;
  so.code_stat_fd = code_stat_fd;
  so.abort_after_sec = rq.wall_sec + 0.5;  // the runner's own alarm came first; this one the code cannot catch
  so.kill_after_sec = rq.wall_sec + 1.0;
  so.start = handed_at;
  link::Served served;
  if (handed) served = link::serve(*world, link_fd, so);
  ::close(link_fd);
  double t3 = now_ms();
  // A code process that reported and closed the link is ending normally: its exit is not waited
  // for (tearing down its copy of the interpreter takes longer than most rollouts), and it dies
  // with this process if it lingers. Without a report, how it ended is the account.
  CodeExit ex = served.have_report ? reap_code(code_pid, 0.0005, /*kill=*/false)
                                   : reap_code(code_pid, std::max(0.0, so.kill_after_sec - (t3 - t2) / 1e3));
  Json code = {{"timed_out", served.timed_out},
               {"report_too_large", served.report_too_large},
               {"protocol_error", served.protocol_error},
               {"wall_ms", served.wall_ms},
               {"report_ms", served.report_ms},
               {"started", handed}};
  if (served.have_report) code["report"] = served.report;
  if (served.report_cpu_ms >= 0) code["report_cpu_ms"] = served.report_cpu_ms;
  if (ex.reaped) {
    code["cpu_ms"] = cpu_ms_of(ex.ru);
    code["max_rss_kb"] = ex.ru.ru_maxrss;
    if (WIFEXITED(ex.status)) code["exit_code"] = WEXITSTATUS(ex.status);
    if (WIFSIGNALED(ex.status)) code["signal"] = WTERMSIG(ex.status);
  }
  Json out;
  out["code"] = std::move(code);
  // Where a rollout's fixed cost goes (ms): reading its request, the world, confinement, the
  // code (its own confinement and the runner included).
  out["phases_ms"] = {{"warm_up", rq.warm_up_ms}, {"waited", rq.waited_ms}, {"request", t0 - start_ms},
                      {"world", t1 - t0},         {"confine", t2 - t1},      {"runner", t3 - t2},
                      {"end_abs", now_ms()}};
  // What still moves when the code ends (a tower its last motion knocked over) comes to rest
  // before the final scene is read.
  Status settled = world->settle();
  // The code may have left suction on with an object held: what it holds is part of the scene.
  out["final_scene"] = format::to_json(world->scene());
  out["warnings"] = world->warnings();
  if (!settled) out["warnings"].push_back(settled.error().message);
  out["grasped"] = world->grasped();
  out["sim_time"] = world->time();
  if (rq.trajectory) out["trajectory"] = trajectory_json(world->trajectory());
  finish(out, 0);
}

// ---- the zygote's loop -------------------------------------------------------------------------

struct Child {
  std::uint64_t id = 0;
  pid_t pid = -1;
  int result_fd = -1, fault_fd = -1;
  int pidfd = -1;  // readable when the child has exited: the loop wakes at once to reap it
  std::string result, fault;
  bool result_eof = false, fault_eof = false, timed_out = false, too_large = false, killed = false;
  bool answered = false;  // the result came complete before the child exited
  bool scratch_full = false;
  Clock::time_point next_scratch_check;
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

std::uintmax_t scratch_bytes(const std::string& dir) {
  std::uintmax_t total = 0;
  std::error_code ec;
  for (auto it = std::filesystem::recursive_directory_iterator(dir, ec); !ec && it != std::filesystem::recursive_directory_iterator();
       it.increment(ec))
    if (it->is_regular_file(ec)) total += it->file_size(ec);
  return total;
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
    // A code process whose simulator process was killed comes here to be reaped.
    ::prctl(PR_SET_CHILD_SUBREAPER, 1);
    ensure_spare();  // the first rollout's child warms up while skl prepares its request
    for (;;) {
      std::vector<pollfd> fds;
      fds.push_back({m_sock, POLLIN, 0});
      for (auto& [pid, c] : m_children) {
        if (c.result_fd >= 0) fds.push_back({c.result_fd, POLLIN, 0});
        if (c.fault_fd >= 0) fds.push_back({c.fault_fd, POLLIN, 0});
        if (c.pidfd >= 0) fds.push_back({c.pidfd, POLLIN, 0});
      }
      // Wake for the nearest deadline; without pidfds, poll for exits every 5 ms.
      int timeout = -1;
      for (auto& [pid, c] : m_children) {
        auto left = std::chrono::duration_cast<std::chrono::milliseconds>(c.deadline - Clock::now()).count() + 1;
        int t = static_cast<int>(std::clamp<long long>(left, 0, c.pidfd >= 0 ? 1000 : 5));
        timeout = timeout < 0 ? t : std::min(timeout, t);
      }
      int n = ::poll(fds.data(), fds.size(), timeout);
      if (n < 0 && errno != EINTR) die(std::string("poll: ") + std::strerror(errno));
      for (auto& [pid, c] : m_children) {
        if (c.result_fd >= 0) drain(c.result_fd, c.result, c.result_eof, k_max_result, &c.too_large);
        if (c.fault_fd >= 0) drain(c.fault_fd, c.fault, c.fault_eof, k_max_fault, nullptr);
        if (!c.killed && !c.answered && Clock::now() >= c.next_scratch_check) {
          c.next_scratch_check = Clock::now() + std::chrono::milliseconds(100);
          c.scratch_full = scratch_bytes(c.scratch) > k_max_scratch;
        }
        if ((c.too_large || c.scratch_full || Clock::now() > c.deadline) && !c.killed) {
          if (!c.too_large && !c.scratch_full) c.timed_out = true;
          c.killed = true;
          ::kill(-c.pid, SIGKILL);
          ::kill(c.pid, SIGKILL);
        }
      }
      for (auto& [pid, c] : m_children)
        if (!c.answered && !c.killed && c.result_eof && c.fault_eof && !c.result.empty()) answer(c, nullptr, 0);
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
    if (m_spare) {
      ::kill(m_spare->pid, SIGKILL);
      ::waitpid(m_spare->pid, nullptr, 0);
      std::error_code ec;
      std::filesystem::remove_all(m_spare->scratch, ec);
    }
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
      if (op == "unpickle") return unpickle(id, j);
      if (op == "shutdown") shutdown_and_exit();
    } catch (std::exception& e) {
      return respond({{"id", id}, {"error", e.what()}});
    }
    respond({{"id", id}, {"error", "unknown op '" + op + "'"}});
  }

  void parse(std::uint64_t id, const Json& j) {
    std::string what = j.at("what").get<std::string>();
    if (what != "split" && what != "header" && what != "calls" && what != "check" && what != "cap_convert" &&
        what != "free_calls")
      return respond({{"id", id}, {"error", "unknown parse helper '" + what + "'"}});
    py::object helpers = py::module_::import("skl_parsing");
    py::object r;
    std::string code = j.at("code").get<std::string>(), arg = j.value("arg", "");
    try {
      r = what == "split" || what == "cap_convert" ? helpers.attr(what.c_str())(code, arg) : helpers.attr(what.c_str())(code);
    } catch (py::error_already_set& e) {
      return respond({{"id", id}, {"error", std::string("parse helper failed: ") + e.what()}});
    }
    respond({{"id", id}, {"result", to_json(r)}});
  }

  // A cap_options pickle (hex in "data", kind "example" or "skill") read by skl_capread.py in a
  // child confined like a code process (rlimits: 1 GiB more address space, 20 s CPU; Landlock;
  // seccomp): a pickle is untrusted input, so it is never loaded in this process. The child
  // writes one message to a pipe; after 30 s wall it is killed.
  void unpickle(std::uint64_t id, const Json& j) {
    const std::string kind = j.at("kind").get<std::string>(), hex = j.at("data").get<std::string>();
    if (kind != "example" && kind != "skill") return respond({{"id", id}, {"error", "unknown pickle kind '" + kind + "'"}});
    std::string data;
    if (hex.size() % 2 != 0) return respond({{"id", id}, {"error", "bad pickle data"}});
    data.reserve(hex.size() / 2);
    auto nibble = [](char c) { return c >= '0' && c <= '9' ? c - '0' : c >= 'a' && c <= 'f' ? c - 'a' + 10 : -1; };
    for (size_t i = 0; i < hex.size(); i += 2) {
      int hi = nibble(hex[i]), lo = nibble(hex[i + 1]);
      if (hi < 0 || lo < 0) return respond({{"id", id}, {"error", "bad pickle data"}});
      data.push_back(static_cast<char>(hi * 16 + lo));
    }
    std::string scratch = m_scratch_parent + "/skl-unpickle-XXXXXX";
    if (!::mkdtemp(scratch.data()))
      return respond({{"id", id}, {"error", "cannot create a scratch directory: " + std::string(std::strerror(errno))},
                      {"environment", true}});
    auto cleanup = [&] {
      std::error_code ec;
      std::filesystem::remove_all(scratch, ec);
    };
    int rp[2];
    if (::pipe2(rp, O_CLOEXEC) != 0) {
      cleanup();
      return respond({{"id", id}, {"error", std::string("pipe: ") + std::strerror(errno)}, {"environment", true}});
    }
    std::fflush(nullptr);
    PyOS_BeforeFork();
    pid_t parent = ::getpid();
    pid_t pid = ::fork();
    if (pid == 0) {
      become_child(parent, {rp[1]}, scratch);  // the reply pipe on fd 3
      ::signal(SIGXFSZ, SIG_IGN);
      sandbox::ChildLimits limits;
      limits.address_space_bytes = m_base_vsize + (1ull << 30);
      limits.cpu_sec = 20;
      Json reply;
      if (auto err = sandbox::confine(m_prepared, scratch, limits, /*scope_signals=*/true); !err.empty()) {
        reply = {{"error", "cannot confine the pickle reader: " + err}, {"environment", true}};
      } else {
        try {
          py::object r = py::module_::import("skl_capread").attr("read_message")(py::bytes(data), kind);
          reply = to_json(r);
        } catch (py::error_already_set& e) {
          reply = {{"error", std::string("the pickle reader failed: ") + e.what()}};
        } catch (std::exception& e) {
          reply = {{"error", std::string("the pickle reader failed: ") + e.what()}};
        }
      }
      proto::send_message(3, reply.dump(-1, ' ', false, Json::error_handler_t::replace));
      std::_Exit(0);
    }
    PyOS_AfterFork_Parent();
    ::close(rp[1]);
    if (pid < 0) {
      ::close(rp[0]);
      cleanup();
      return respond({{"id", id}, {"error", std::string("fork: ") + std::strerror(errno)}, {"environment", true}});
    }
    // Everything the child writes, until it closes the pipe or the deadline passes.
    std::string got;
    bool timed_out = false;
    auto deadline = Clock::now() + std::chrono::seconds(30);
    for (;;) {
      auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now()).count();
      if (left <= 0) {
        timed_out = true;
        break;
      }
      pollfd pf{rp[0], POLLIN, 0};
      int n = ::poll(&pf, 1, static_cast<int>(std::min<long long>(left, 1000)));
      if (n < 0 && errno == EINTR) continue;
      if (n <= 0) continue;
      char buf[65536];
      ssize_t r = ::read(rp[0], buf, sizeof buf);
      if (r < 0 && errno == EINTR) continue;
      if (r <= 0) break;
      got.append(buf, static_cast<size_t>(r));
      if (got.size() > (64u << 20)) break;  // far more than any record holds
    }
    ::close(rp[0]);
    ::kill(-pid, SIGKILL), ::kill(pid, SIGKILL);
    int status = 0;
    ::waitpid(pid, &status, 0);
    cleanup();
    if (timed_out) return respond({{"id", id}, {"error", "reading the pickle took longer than 30 s: stopped"}});
    Json reply;
    if (got.size() >= 4) {
      std::uint32_t len = static_cast<std::uint8_t>(got[0]) | static_cast<std::uint8_t>(got[1]) << 8 |
                          static_cast<std::uint8_t>(got[2]) << 16 | static_cast<std::uint32_t>(static_cast<std::uint8_t>(got[3])) << 24;
      if (len == got.size() - 4) reply = Json::parse(got.substr(4), nullptr, false);
    }
    if (reply.is_discarded() || !reply.is_object() || (!reply.contains("result") && !reply.contains("error"))) {
      std::string why = WIFSIGNALED(status) ? std::string("it was killed by ") + strsignal(WTERMSIG(status))
                                            : "it ended without an answer";
      if (WIFSIGNALED(status) && WTERMSIG(status) == SIGXCPU) why = "it used more than 20 s of CPU";
      return respond({{"id", id}, {"error", "the pickle reader failed: " + why}});
    }
    if (reply.contains("error"))
      return respond({{"id", id}, {"error", reply.value("error", std::string("?"))},
                      {"environment", reply.value("environment", false)}});
    respond({{"id", id}, {"result", reply["result"]}});
  }

  // In a child just forked from the zygote (`parent`): Python's after-fork work, death with the
  // zygote, its own process group, /dev/null on 0-2, `fds` on 3, 4, … in order and every other
  // descriptor closed, the scratch directory as its working directory. Exits on failure.
  static void become_child(pid_t parent, std::initializer_list<int> fds, const std::string& scratch) {
    PyOS_AfterFork_Child();
    ::prctl(PR_SET_PDEATHSIG, SIGKILL);
    if (::getppid() != parent) std::_Exit(73);
    ::setpgid(0, 0);
    // Move the ends out of the way first: dup2 onto a low number could clobber another.
    std::vector<int> high;
    for (int fd : fds) high.push_back(::fcntl(fd, F_DUPFD, 100));
    int devnull = ::open("/dev/null", O_RDWR);
    if (devnull < 0 || std::find(high.begin(), high.end(), -1) != high.end()) std::_Exit(75);
    ::dup2(devnull, 0), ::dup2(devnull, 1), ::dup2(devnull, 2);
    for (size_t i = 0; i < high.size(); ++i) ::dup2(high[i], static_cast<int>(3 + i));
    ::syscall(SYS_close_range, static_cast<unsigned>(3 + high.size()), ~0u, 0u);
    if (::chdir(scratch.c_str()) != 0) std::_Exit(74);
  }

  // A forked child, set up up to the point where it needs its request: std fds, pipes, its
  // scratch directory, Python's after-fork work, and a warm-up run of the runner (which copies
  // the pages a rollout touches, the main cost of a fresh fork on this machine). One spare waits
  // at all times, so a rollout starts without paying for the fork.
  struct Spare {
    pid_t pid = -1;
    int request_fd = -1, result_fd = -1, fault_fd = -1;
    std::string scratch;
    double forked_ms = 0;
  };

  Result<Spare> fork_child() {
    Spare sp;
    sp.scratch = m_scratch_parent + "/skl-rollout-XXXXXX";
    if (!::mkdtemp(sp.scratch.data()))
      return Error::environment("cannot create a scratch directory in " + m_scratch_parent + ": " + std::strerror(errno));
    int qp[2], rp[2], fp[2];
    if (::pipe2(qp, O_CLOEXEC) != 0 || ::pipe2(rp, O_CLOEXEC) != 0 || ::pipe2(fp, O_CLOEXEC) != 0) {
      std::error_code ec;
      std::filesystem::remove_all(sp.scratch, ec);
      return Error::environment(std::string("pipe: ") + std::strerror(errno));
    }
    std::fflush(nullptr);
    PyOS_BeforeFork();
    pid_t parent = ::getpid();
    sp.forked_ms = now_ms();
    pid_t pid = ::fork();
    if (pid == 0) {
      become_child(parent, {rp[1], fp[1], qp[0]}, sp.scratch);  // result 3, fault 4, request 5
      child_main(sp.scratch, sp.forked_ms);
    }
    PyOS_AfterFork_Parent();
    ::close(qp[0]), ::close(rp[1]), ::close(fp[1]);
    if (pid < 0) {
      ::close(qp[1]), ::close(rp[0]), ::close(fp[0]);
      std::error_code ec;
      std::filesystem::remove_all(sp.scratch, ec);
      return Error::environment(std::string("fork: ") + std::strerror(errno));
    }
    ::setpgid(pid, pid);  // also from this side, so a kill cannot race the child's own
    sp.pid = pid, sp.request_fd = qp[1], sp.result_fd = rp[0], sp.fault_fd = fp[0];
    return sp;
  }

  // In the child, which becomes the rollout's simulator process: forks the code process, serves
  // its warm-up on an empty world, waits for the request on fd 5, runs it.
  [[noreturn]] void child_main(const std::string& scratch, double forked_ms) {
    int sv[2];
    if (::socketpair(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0, sv) != 0) std::_Exit(76);
    std::fflush(nullptr);
    PyOS_BeforeFork();
    pid_t self = ::getpid();
    pid_t code_pid = ::fork();
    if (code_pid == 0) {
      PyOS_AfterFork_Child();
      ::prctl(PR_SET_PDEATHSIG, SIGKILL);  // seccomp keeps the code from clearing it
      if (::getppid() != self) std::_Exit(73);
      // Never the result channel nor the request: the code's only ways out are the link and
      // the fault pipe (fd 4, read as diagnostics only).
      ::close(3), ::close(5), ::close(sv[0]);
      code_process_main(sv[1], m_prepared, scratch, m_base_vsize);
    }
    PyOS_AfterFork_Parent();
    ::close(sv[1]);
    ::close(4);  // the fault pipe is the code process's: it ends when that process does
    if (code_pid < 0) finish({{"internal_error", std::string("fork: ") + std::strerror(errno)}}, 77);
    // Its CPU time, read later through this descriptor (Landlock leaves other processes' /proc out).
    int code_stat_fd = ::open(("/proc/" + std::to_string(code_pid) + "/stat").c_str(), O_RDONLY | O_CLOEXEC);
    bool code_ready = false;
    {
      auto empty = sim::World::create(format::Scene{});
      link::ServeOptions so;
      so.stop_at_ready = true;
      if (empty) code_ready = link::serve(*empty, sv[0], so).ready;
    }
    double warm_ms = now_ms();
    std::string text;
    if (!proto::recv_message(5, text)) {  // the zygote is gone or shutting down
      ::kill(code_pid, SIGKILL);
      std::_Exit(0);
    }
    ::close(5);
    double got_ms = now_ms();
    Request rq;
    try {
      rq = parse_request(Json::parse(text));
    } catch (std::exception& e) {
      ::kill(code_pid, SIGKILL);
      finish({{"setup_error", std::string("bad request: ") + e.what()}}, 72);
    }
    // How long the request waited for this child to finish warming up (0 when it was ready).
    double handoff_ms = Json::parse(text, nullptr, false).value("handoff_ms", got_ms);
    rq.waited_ms = std::max(0.0, warm_ms - handoff_ms);
    rq.warm_up_ms = warm_ms - forked_ms;
    run_rollout(rq, m_prepared, scratch, m_base_vsize, std::max(handoff_ms, warm_ms), code_pid, sv[0], code_ready,
                code_stat_fd);
  }

  static Request parse_request(const Json& j) {
    Request rq;
    rq.id = j.value("id", 0ull);
    rq.body = j.at("request");
    auto scene = format::scene_from_json(j.at("scene"), "the rollout's scene");
    if (!scene) throw std::runtime_error(scene.error().message);
    rq.scene = std::move(*scene);
    rq.wall_sec = rq.body.value("wall_sec", 120.0);
    rq.cpu_sec = rq.body.value("cpu_sec", rq.wall_sec);
    rq.memory_mb = j.value("memory_mb", 2048ull);
    rq.trajectory = j.value("trajectory", false);
    rq.cache_queries = j.value("cache_queries", true);
    return rq;
  }

  void ensure_spare() {
    if (m_spare) return;
    if (auto sp = fork_child()) m_spare = std::move(*sp);
  }

  void start_rollout(std::uint64_t id, const Json& j) {
    Request rq;
    try {
      rq = parse_request(j);  // bad requests are answered here, before any child sees them
    } catch (std::exception& e) {
      return respond({{"id", id}, {"error", e.what()}});
    }
    ensure_spare();
    if (!m_spare) {
      auto sp = fork_child();
      if (!sp) return respond({{"id", id}, {"error", sp.error().message}});
      m_spare = std::move(*sp);
    }
    Spare sp = std::move(*m_spare);
    m_spare.reset();
    Json handed = j;
    handed["handoff_ms"] = now_ms();
    if (!proto::send_message(sp.request_fd, handed.dump(-1, ' ', false, Json::error_handler_t::replace))) {
      // The spare died while waiting (it is reaped as an unknown child): fork a fresh one.
      ::close(sp.request_fd), ::close(sp.result_fd), ::close(sp.fault_fd);
      ::kill(sp.pid, SIGKILL);
      std::error_code ec;
      std::filesystem::remove_all(sp.scratch, ec);
      auto fresh = fork_child();
      if (!fresh) return respond({{"id", id}, {"error", fresh.error().message}});
      sp = std::move(*fresh);
      if (!proto::send_message(sp.request_fd, j.dump(-1, ' ', false, Json::error_handler_t::replace)))
        return respond({{"id", id}, {"error", std::string("cannot hand the rollout to a child: ") + std::strerror(errno)}});
    }
    ::close(sp.request_fd);
    Child c;
    c.id = id;
    c.pid = sp.pid;
    c.result_fd = sp.result_fd;
    c.fault_fd = sp.fault_fd;
    ::fcntl(c.result_fd, F_SETFL, O_NONBLOCK);
    ::fcntl(c.fault_fd, F_SETFL, O_NONBLOCK);
    c.start = Clock::now();
    c.deadline = c.start + std::chrono::microseconds(static_cast<long long>((rq.wall_sec + k_kill_grace_sec) * 1e6));
    c.scratch = sp.scratch;
    c.pidfd = static_cast<int>(::syscall(SYS_pidfd_open, c.pid, 0));
    m_children.emplace(c.pid, std::move(c));
    ensure_spare();  // the next rollout's child warms up while this one runs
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
      if (!c.answered) answer(c, &ru, status);
      std::error_code ec;
      std::filesystem::remove_all(c.scratch, ec);
      if (c.pidfd >= 0) ::close(c.pidfd);
      m_children.erase(it);
    }
  }

  // Relays a child's result to skl: at its exit (with its status and resource use), or as soon as
  // its result is complete (ru null: the child's own figures are in the result).
  void answer(Child& c, const rusage* ru, int status) {
    c.answered = true;
    double wall_ms = std::chrono::duration<double, std::milli>(Clock::now() - c.start).count();
    Json r = {{"id", c.id},          {"result", c.result},          {"fault", c.fault},
              {"timed_out", c.timed_out}, {"result_too_large", c.too_large}, {"wall_ms", wall_ms},
              {"scratch_full", c.scratch_full}, {"reaped_abs_ms", now_ms()}};
    if (ru) {
      r["cpu_ms"] = (ru->ru_utime.tv_sec + ru->ru_stime.tv_sec) * 1e3 + (ru->ru_utime.tv_usec + ru->ru_stime.tv_usec) / 1e3;
      r["max_rss_kb"] = ru->ru_maxrss;
      if (WIFEXITED(status)) r["exit_code"] = WEXITSTATUS(status);
      if (WIFSIGNALED(status)) r["signal"] = WTERMSIG(status);
    }
    respond(r);
  }

  int m_sock;
  sandbox::Prepared m_prepared;
  std::string m_scratch_parent;
  std::uint64_t m_base_vsize;
  std::map<pid_t, Child> m_children;
  std::optional<Spare> m_spare;
};

}  // namespace
}  // namespace skl::runtime

namespace skl::runtime {
namespace {

// ---- The persistent zygote (--serve) ------------------------------------------------------------
// A runtime that outlives the skl that started it, so the next skl does not pay for the
// interpreter, numpy and scipy again (docs/ARCHITECTURE.md, "The persistent runtime"). It listens
// on a Unix socket in a directory only its user can enter; each connection gets a fork of the
// imported interpreter that serves it exactly as a zygote started with --fd serves skl.

struct ServeSetup {
  int listen_fd = -1, lock_fd = -1;
  std::string path;
};

// Takes the socket's lock and binds it, then detaches: the process skl started exits (0 when the
// socket is bound, by this daemon or by one already running) and the daemon goes on in a new
// session with no terminal and none of skl's descriptors. Returns only in the daemon.
std::optional<ServeSetup> bind_and_detach(const std::string& path) {
  ServeSetup s;
  s.path = path;
  const std::string lock = path + ".lock";
  // A daemon that idles out removes its lock file while holding it: a lock taken on a file that
  // is no longer (or not yet again) at the path guards nothing, so take it again.
  for (int attempt = 0;; ++attempt) {
    s.lock_fd = ::open(lock.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0600);
    if (s.lock_fd < 0 || attempt == 5) std::_Exit(1);
    if (::flock(s.lock_fd, LOCK_EX | LOCK_NB) != 0) std::_Exit(errno == EWOULDBLOCK ? 0 : 1);  // one runs
    struct stat held{}, now{};
    if (::fstat(s.lock_fd, &held) == 0 && ::stat(lock.c_str(), &now) == 0 && held.st_ino == now.st_ino &&
        held.st_dev == now.st_dev)
      break;
    ::close(s.lock_fd);
  }
  // Ours now: a socket file left by a daemon that was killed is stale.
  ::unlink(path.c_str());
  s.listen_fd = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
  sockaddr_un addr{};
  addr.sun_family = AF_UNIX;
  if (s.listen_fd < 0 || path.size() >= sizeof addr.sun_path) std::_Exit(1);
  std::memcpy(addr.sun_path, path.c_str(), path.size() + 1);
  mode_t old = ::umask(0077);
  int rc = ::bind(s.listen_fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr);
  ::umask(old);
  if (rc != 0 || ::listen(s.listen_fd, 64) != 0) std::_Exit(1);
  pid_t pid = ::fork();
  if (pid < 0) std::_Exit(1);
  if (pid > 0) std::_Exit(0);  // bound: clients may connect (they wait in the backlog)
  ::setsid();
  // Not the first client's directory (it may be a temp dir about to go, or on a disk to unmount);
  // rollouts run in their scratch directories anyway.
  if (::chdir("/") != 0) std::_Exit(1);
  int devnull = ::open("/dev/null", O_RDWR);
  if (devnull < 0) std::_Exit(1);
  ::dup2(devnull, 0), ::dup2(devnull, 1), ::dup2(devnull, 2);
  // Nothing of skl's may stay open here (a pipe of a test harness would wait for this process).
  int keep_lo = std::min(s.lock_fd, s.listen_fd), keep_hi = std::max(s.lock_fd, s.listen_fd);
  ::syscall(SYS_close_range, 3u, static_cast<unsigned>(keep_lo - 1), 0u);
  ::syscall(SYS_close_range, static_cast<unsigned>(keep_lo + 1), static_cast<unsigned>(keep_hi - 1), 0u);
  ::syscall(SYS_close_range, static_cast<unsigned>(keep_hi + 1), ~0u, 0u);
  return s;
}

// In a connection's own process: the client says where scratch directories go, gets the ready
// message, and is served until it shuts down or disconnects.
[[noreturn]] void serve_connection(int conn, sandbox::Prepared prepared, Json ready) {
  ::signal(SIGCHLD, SIG_DFL);
  pollfd p{conn, POLLIN, 0};
  std::string text;
  if (::poll(&p, 1, 10000) <= 0 || !proto::recv_message(conn, text)) std::_Exit(0);
  Json hello = Json::parse(text, nullptr, false);
  std::string scratch = hello.is_object() ? hello.value("scratch", "") : "";
  if (hello.is_discarded() || hello.value("op", "") != "hello" || scratch.empty() || scratch[0] != '/') {
    proto::send_message(conn, Json({{"ready", false}, {"error", "bad hello"}}).dump());
    std::_Exit(0);
  }
  ready["daemon"] = {{"pid", ::getppid()}};
  if (!proto::send_message(conn, ready.dump())) std::_Exit(0);
  Zygote(conn, std::move(prepared), scratch).loop();
  std::_Exit(0);
}

// The daemon: one process per connection, forked from the imported interpreter; exits after
// idle_sec with no connection (and removes its socket first).
[[noreturn]] void serve(const ServeSetup& s, const sandbox::Prepared& prepared, const Json& ready, double idle_sec) {
  using Clock = std::chrono::steady_clock;
  auto last = Clock::now();
  int live = 0;
  for (;;) {
    while (::waitpid(-1, nullptr, WNOHANG) > 0) --live, last = Clock::now();
    if (live <= 0 && std::chrono::duration<double>(Clock::now() - last).count() >= idle_sec) {
      ::unlink(s.path.c_str());
      ::unlink((s.path + ".lock").c_str());
      std::_Exit(0);
    }
    pollfd p{s.listen_fd, POLLIN, 0};
    if (::poll(&p, 1, 1000) <= 0) continue;
    int conn = ::accept4(s.listen_fd, nullptr, nullptr, SOCK_CLOEXEC);
    if (conn < 0) continue;
    ucred cred{};
    socklen_t len = sizeof cred;
    if (::getsockopt(conn, SOL_SOCKET, SO_PEERCRED, &cred, &len) != 0 || cred.uid != ::getuid()) {
      ::close(conn);  // the directory is private; this is the second fence
      continue;
    }
    std::fflush(nullptr);
    PyOS_BeforeFork();
    pid_t pid = ::fork();
    if (pid == 0) {
      PyOS_AfterFork_Child();
      ::close(s.listen_fd), ::close(s.lock_fd);
      serve_connection(conn, prepared, ready);
    }
    PyOS_AfterFork_Parent();
    ::close(conn);
    if (pid > 0) ++live;
    last = Clock::now();
  }
}

}  // namespace
}  // namespace skl::runtime

#ifdef __SANITIZE_ADDRESS__
// The sanitizer build (scripts/run.sh sanitize): skl-runtime gets a trimmed environment, so its
// ASan settings are compiled in. Two defaults would change what the rollout tests measure of
// hostile code rather than find a bug in skl: an allocation past the code's memory limit must
// fail (Python's MemoryError), not abort the process, and a segfault the code provokes on purpose
// must reach the fault handler that reports its line (a segfault of skl's own code still ends the
// rollout as a crash, without ASan's report).
extern "C" const char* __asan_default_options() { return "allocator_may_return_null=1:handle_segv=0:detect_leaks=1"; }
#endif

int main(int argc, char** argv) {
  using namespace skl::runtime;
  int sock = -1;
  std::string scratch_parent = "/tmp", serve_path;
  double idle_sec = 600;
  for (int i = 1; i + 1 < argc; i += 2) {
    std::string a = argv[i];
    if (a == "--fd") sock = std::atoi(argv[i + 1]);
    else if (a == "--scratch") scratch_parent = argv[i + 1];
    else if (a == "--serve") serve_path = argv[i + 1];
    else if (a == "--idle") idle_sec = std::atof(argv[i + 1]);
  }
  if (sock < 0 && serve_path.empty()) {
    std::fprintf(stderr, "usage: skl-runtime --fd N [--scratch DIR] | --serve SOCKET [--idle SEC]\n"
                         "  started by skl; not meant to be run by hand\n");
    return 2;
  }
  std::optional<ServeSetup> served;
  if (!serve_path.empty()) served = bind_and_detach(serve_path);
  else ::prctl(PR_SET_PDEATHSIG, SIGKILL);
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
    // Everything imported so far is permanent: moved out of the collector's generations, so a
    // collection in a child never walks (and so copies) the pages of the inherited objects.
    py::module_ gc = py::module_::import("gc");
    gc.attr("collect")();
    gc.attr("freeze")();
    sandbox::Prepared prepared;
    if (auto err = sandbox::prepare(prepared); !err.empty()) {
      if (served) std::_Exit(1);  // its clients see the connection close and start a runtime of their own
      proto::send_message(sock, Json({{"ready", false}, {"error", "cannot prepare the sandbox: " + err}}).dump());
      return 1;
    }
    if (prepared.landlock_abi < 1) {
      if (served) std::_Exit(1);
      proto::send_message(sock, Json({{"ready", false}, {"error", "the kernel has no Landlock: skl cannot confine skill code"}}).dump());
      return 1;
    }
    ready = {{"ready", true},
             {"python", py::str(sys.attr("version")).cast<std::string>()},
             {"numpy", py::module_::import("numpy").attr("__version__").cast<std::string>()},
             {"landlock_abi", prepared.landlock_abi},
             {"modules", loaded}};
    if (served) serve(*served, prepared, ready, idle_sec);
    if (!proto::send_message(sock, ready.dump())) return 1;
    Zygote(sock, std::move(prepared), scratch_parent).loop();
  } catch (py::error_already_set& e) {
    if (served) std::_Exit(1);
    proto::send_message(sock, Json({{"ready", false}, {"error", std::string("Python failed to start: ") + e.what()}}).dump());
    return 1;
  }
  return 0;
}
