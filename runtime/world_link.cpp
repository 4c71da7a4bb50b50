#include "runtime/world_link.h"

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <optional>

#include "repo_format/json_io.h"
#include "repo_format/records.h"
#include "sim/world.h"

namespace skl::runtime::link {
namespace {

// A reply: this header, `n_values` doubles, `text_len` bytes.
struct ReplyHeader {
  std::uint32_t n_values, text_len, robot_error, flag, n_state, pad;
};

constexpr std::uint32_t k_max_reply_text = 64u << 20;

bool write_exact(int fd, const void* p, size_t n) {
  const char* d = static_cast<const char*>(p);
  while (n > 0) {
    ssize_t w = ::send(fd, d, n, MSG_NOSIGNAL);
    if (w < 0) {
      if (errno == EINTR) continue;
      if (errno == EAGAIN) {
        pollfd pf{fd, POLLOUT, 0};
        ::poll(&pf, 1, 100);
        continue;
      }
      return false;
    }
    d += w;
    n -= static_cast<size_t>(w);
  }
  return true;
}

bool read_exact(int fd, void* p, size_t n) {
  char* d = static_cast<char*>(p);
  while (n > 0) {
    ssize_t r = ::read(fd, d, n);
    if (r < 0 && errno == EINTR) continue;
    if (r <= 0) return false;
    d += r;
    n -= static_cast<size_t>(r);
  }
  return true;
}

bool send_reply(int fd, const Reply& r) {
  ReplyHeader h{static_cast<std::uint32_t>(r.values.size()), static_cast<std::uint32_t>(r.text.size()),
                r.robot_error ? 1u : 0u, r.flag ? 1u : 0u, static_cast<std::uint32_t>(r.state.size()), 0};
  // One buffer, one send.
  const size_t nv = r.values.size() * sizeof(double), ns = r.state.size() * sizeof(double);
  std::string buf(sizeof h + nv + ns + r.text.size(), '\0');
  char* at = buf.data();
  std::memcpy(at, &h, sizeof h), at += sizeof h;
  if (nv) std::memcpy(at, r.values.data(), nv), at += nv;
  if (ns) std::memcpy(at, r.state.data(), ns), at += ns;
  if (!r.text.empty()) std::memcpy(at, r.text.data(), r.text.size());
  return write_exact(fd, buf.data(), buf.size());
}

Reply values(std::initializer_list<double> v) {
  Reply r;
  r.values.assign(v);
  return r;
}

Reply pose_reply(const sim::Pose& X) { return values({X.p.x, X.p.y, X.p.z, X.q.x, X.q.y, X.q.z, X.q.w}); }

Reply robot_error(std::string message) {
  Reply r;
  r.robot_error = true;
  r.text = std::move(message);
  return r;
}

Reply flag_reply(bool b) {
  Reply r;
  r.flag = b;
  return r;
}

// A pose from 7 numbers of a call, checked as the bindings checked it before the split.
std::optional<sim::Pose> pose_from(const double* v, std::string& why, const char* what) {
  for (int i = 0; i < 7; ++i)
    if (!std::isfinite(v[i])) {
      why = std::string(what) + " has a number that is not finite";
      return std::nullopt;
    }
  double n = std::sqrt(v[3] * v[3] + v[4] * v[4] + v[5] * v[5] + v[6] * v[6]);
  if (n < 1e-9) {
    why = std::string(what) + " has a zero rotation quaternion";
    return std::nullopt;
  }
  return sim::Pose{{v[0], v[1], v[2]}, sim::normalized(sim::Quat{v[3], v[4], v[5], v[6]})};
}

std::vector<double> state_of(const sim::World& w) {
  std::vector<double> s;
  const size_t n = w.object_ids().size();
  s.reserve(k_state_head + n * k_state_per_object);
  auto pose = [&](const sim::Pose& X) {
    for (double v : {X.p.x, X.p.y, X.p.z, X.q.x, X.q.y, X.q.z, X.q.w}) s.push_back(v);
  };
  s.push_back(w.time());
  s.push_back(w.check_grasp() ? 1 : 0);
  pose(w.end_effector_pose());
  for (size_t i = 0; i < n; ++i) {
    int k = static_cast<int>(i);
    pose(w.object_pose_yaw(k));
    pose(w.object_pose(k));
    sim::Aabb b = w.object_bbox(k);
    for (double v : {b.lo.x, b.lo.y, b.lo.z, b.hi.x, b.hi.y, b.hi.z}) s.push_back(v);
  }
  return s;
}

Reply dispatch(sim::World& w, const Call& c) {
  auto n = static_cast<std::int64_t>(w.object_ids().size());
  auto needs_index = [&](Op op) {
    return op == Op::pose || op == Op::pose_full || op == Op::size || op == Op::color || op == Op::bbox || op == Op::pick;
  };
  if (needs_index(c.op) && (c.index < 0 || c.index >= n)) return robot_error("no object with index " + std::to_string(c.index));
  std::string why;
  switch (c.op) {
    case Op::objects: {
      format::Json a = format::Json::array();
      for (std::int64_t i = 0; i < n; ++i) {
        const auto& o = w.object(static_cast<int>(i));
        a.push_back({{"id", o.id},
                     {"type", o.type},
                     {"color", o.color.empty() ? format::Json(nullptr) : format::Json(o.color)},
                     {"size", {o.size[0], o.size[1], o.size[2]}},
                     {"category", o.category}});
      }
      Reply r;
      r.text = a.dump(-1, ' ', false, format::Json::error_handler_t::replace);
      return r;
    }
    case Op::pose: return pose_reply(w.object_pose_yaw(c.index));
    case Op::pose_full: return pose_reply(w.object_pose(c.index));
    case Op::size: {
      const auto& s = w.object(c.index).size;
      return values({s[0], s[1], s[2]});
    }
    case Op::color: {
      Reply r;
      r.text = w.object(c.index).color;
      r.flag = r.text.empty();
      return r;
    }
    case Op::bbox: {
      sim::Aabb b = w.object_bbox(c.index);
      return values({b.lo.x, b.lo.y, b.lo.z, b.hi.x, b.hi.y, b.hi.z});
    }
    case Op::ee_pose: return pose_reply(w.end_effector_pose());
    case Op::put: {
      auto pick = pose_from(c.v, why, "pick_pose");
      if (!pick) return robot_error(why);
      auto place = pose_from(c.v + 7, why, "place_pose");
      if (!place) return robot_error(why);
      auto r = w.put_first_on_second(*pick, *place);
      if (!r) return robot_error(r.error().message);
      return flag_reply(*r);
    }
    case Op::move: {
      auto pose = pose_from(c.v, why, "pose");
      if (!pose) return robot_error(why);
      auto s = w.move_end_effector_to(*pose, c.flag != 0);
      if (!s) return robot_error(s.error().message);
      return Reply{};
    }
    case Op::pick: {
      auto r = w.pick(c.index);
      if (!r) return robot_error(r.error().message);
      return flag_reply(*r);
    }
    case Op::activate: return flag_reply(w.activate_end_effector().has_value());
    case Op::release: {
      auto s = w.release_end_effector();
      if (!s) return robot_error(s.error().message);
      return Reply{};
    }
    case Op::check_grasp: return flag_reply(w.check_grasp());
    case Op::time: return values({w.time()});
    case Op::state: {
      Reply r;
      r.state = state_of(w);
      return r;
    }
    case Op::ready:
    case Op::report: break;
  }
  return robot_error("unknown call");
}

using Clock = std::chrono::steady_clock;

// utime + stime of the process whose /proc/<pid>/stat is open on `fd`, in ms; -1 when unknown.
double cpu_ms_of_stat(int fd) {
  if (fd < 0) return -1;
  char buf[1024];
  ssize_t n = ::pread(fd, buf, sizeof buf - 1, 0);
  if (n <= 0) return -1;
  buf[n] = '\0';
  // Fields after the command (which may hold spaces and parentheses): state is field 3, utime 14.
  const char* p = std::strrchr(buf, ')');
  if (!p) return -1;
  unsigned long long utime = 0, stime = 0;
  if (std::sscanf(p + 2, "%*c %*d %*d %*d %*d %*d %*u %*u %*u %*u %*u %llu %llu", &utime, &stime) != 2) return -1;
  long hz = ::sysconf(_SC_CLK_TCK);
  return hz > 0 ? (utime + stime) * 1e3 / static_cast<double>(hz) : -1;
}

}  // namespace

Reply Client::call(const Call& c) {
  if (!write_exact(m_fd, &c, sizeof c)) throw LinkError("the simulator is gone");
  ReplyHeader h{};
  if (!read_exact(m_fd, &h, sizeof h)) throw LinkError("the simulator is gone");
  if (h.n_values > 64 || h.text_len > k_max_reply_text || h.n_state > (64u << 20))
    throw LinkError("the simulator sent an impossible reply");
  Reply r;
  r.robot_error = h.robot_error != 0;
  r.flag = h.flag != 0;
  r.values.resize(h.n_values);
  r.state.resize(h.n_state);
  r.text.resize(h.text_len);
  if ((h.n_values && !read_exact(m_fd, r.values.data(), h.n_values * sizeof(double))) ||
      (h.n_state && !read_exact(m_fd, r.state.data(), h.n_state * sizeof(double))) ||
      (h.text_len && !read_exact(m_fd, r.text.data(), h.text_len)))
    throw LinkError("the simulator is gone");
  return r;
}

void Client::send_report(const std::string& json) {
  Call c{};
  c.op = Op::report;
  c.length = static_cast<std::uint32_t>(std::min<size_t>(json.size(), 0xffffffffu));
  if (!write_exact(m_fd, &c, sizeof c) || !write_exact(m_fd, json.data(), c.length)) throw LinkError("the simulator is gone");
}

bool answer_ready(int fd, const std::string& rollout) {
  Reply r;
  r.text = rollout;
  return send_reply(fd, r);
}

Served serve(sim::World& world, int fd, const ServeOptions& o) {
  Served out;
  int flags = ::fcntl(fd, F_GETFL);
  ::fcntl(fd, F_SETFL, flags | O_NONBLOCK);
  auto start = o.start == Clock::time_point{} ? Clock::now() : o.start;
  auto since = [&] { return std::chrono::duration<double>(Clock::now() - start).count(); };
  bool aborted = false, killed = false;
  auto kill_code = [&](int sig) {
    if (o.code_pid > 0) ::kill(o.code_pid, sig);
  };
  std::string buf;             // bytes of the call being read
  size_t report_left = 0;      // bytes of a report still to come
  bool in_report = false;
  char chunk[65536];
  for (;;) {
    int timeout = -1;
    double now = since();
    if (o.abort_after_sec > 0 && !aborted) timeout = static_cast<int>(std::max(0.0, (o.abort_after_sec - now) * 1e3)) + 1;
    else if (o.kill_after_sec > 0 && !killed) timeout = static_cast<int>(std::max(0.0, (o.kill_after_sec - now) * 1e3)) + 1;
    pollfd pf{fd, POLLIN, 0};
    int n = ::poll(&pf, 1, timeout);
    if (n < 0 && errno != EINTR) break;
    now = since();
    if (o.abort_after_sec > 0 && !aborted && now >= o.abort_after_sec) {
      aborted = true;
      out.timed_out = true;
      kill_code(SIGABRT);  // the code's fault handler prints where it was, then it ends
    }
    if (o.kill_after_sec > 0 && !killed && now >= o.kill_after_sec) {
      killed = true;
      out.timed_out = true;
      kill_code(SIGKILL);
    }
    if (n <= 0) continue;
    bool eof = false;
    for (;;) {
      ssize_t r = ::read(fd, chunk, sizeof chunk);
      if (r < 0 && errno == EINTR) continue;
      if (r < 0 && errno == EAGAIN) break;
      if (r <= 0) {
        eof = true;
        break;
      }
      size_t off = 0, got = static_cast<size_t>(r);
      while (off < got) {
        if (in_report) {
          size_t take = std::min(report_left, got - off);
          out.report.append(chunk + off, take);
          off += take;
          report_left -= take;
          if (report_left == 0) in_report = false, out.have_report = true;
          continue;
        }
        size_t take = std::min(sizeof(Call) - buf.size(), got - off);
        buf.append(chunk + off, take);
        off += take;
        if (buf.size() < sizeof(Call)) continue;
        Call c;
        std::memcpy(&c, buf.data(), sizeof c);
        buf.clear();
        if (c.op == Op::report) {
          if (c.length > k_max_report) {
            out.report_too_large = true;
            kill_code(SIGKILL);
            out.wall_ms = since() * 1e3;
            return out;
          }
          out.report.clear();
          out.report_ms = since() * 1e3;
          out.report_cpu_ms = cpu_ms_of_stat(o.code_stat_fd);
          report_left = c.length, in_report = report_left > 0;
          if (!in_report) out.have_report = true;
          continue;
        }
        if (c.op == Op::ready) {
          out.ready = true;
          if (o.stop_at_ready) {
            out.wall_ms = since() * 1e3;
            ::fcntl(fd, F_SETFL, flags);
            return out;
          }
          // Outside warm-up, ready has nothing to run.
          if (!send_reply(fd, robot_error("no rollout to run"))) eof = true;
          continue;
        }
        if (c.op < Op::objects || c.op > Op::state || c.op == Op::report || c.op == Op::ready) {
          out.protocol_error = true;
          kill_code(SIGKILL);
          out.wall_ms = since() * 1e3;
          return out;
        }
        Reply rep;
        try {
          rep = dispatch(world, c);
          if (changes_world(c.op) || c.op == Op::objects) rep.state = state_of(world);
        } catch (const std::exception& e) {
          rep = robot_error(std::string("the simulator failed: ") + e.what());
        }
        if (!send_reply(fd, rep)) {
          eof = true;
          break;
        }
      }
      if (eof) break;
    }
    if (eof) break;
  }
  out.wall_ms = since() * 1e3;
  ::fcntl(fd, F_SETFL, flags);
  return out;
}

}  // namespace skl::runtime::link
