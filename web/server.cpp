// The workbench's HTTP layer: the token, the Host and Origin checks, the static files, and the
// JSON routes (web/routes.cpp answers them from the engine).
#include "web/server.h"

#include <httplib.h>

#include <fcntl.h>
#include <unistd.h>

#include <array>
#include <chrono>
#include <atomic>
#include <cstdio>
#include <thread>

#include "web/assets.h"
#include "web/jobs.h"
#include "web/routes.h"

namespace skl::web {

namespace {

constexpr const char* k_cookie = "skl_token";
constexpr size_t k_max_body = 3u << 20;  // an edit: two fields of up to 1 MiB each (web/body.h), escaped

bool equal_time(const std::string& a, const std::string& b) {
  if (a.size() != b.size()) return false;
  unsigned char d = 0;
  for (size_t i = 0; i < a.size(); ++i) d |= static_cast<unsigned char>(a[i] ^ b[i]);
  return d == 0;
}

std::string cookie_value(const httplib::Request& req, const std::string& name) {
  std::string all = req.get_header_value("Cookie");
  size_t p = 0;
  while (p < all.size()) {
    size_t end = all.find(';', p);
    if (end == std::string::npos) end = all.size();
    std::string part = all.substr(p, end - p);
    size_t b = part.find_first_not_of(' ');
    if (b != std::string::npos) part = part.substr(b);
    if (part.rfind(name + "=", 0) == 0) return part.substr(name.size() + 1);
    p = end + 1;
  }
  return "";
}

const char* mime_of(const std::string& path) {
  auto ends = [&](const char* s) {
    std::string e(s);
    return path.size() >= e.size() && path.compare(path.size() - e.size(), e.size(), e) == 0;
  };
  if (ends(".html")) return "text/html; charset=utf-8";
  if (ends(".js")) return "text/javascript; charset=utf-8";
  if (ends(".css")) return "text/css; charset=utf-8";
  if (ends(".png")) return "image/png";
  if (ends(".gif")) return "image/gif";
  if (ends(".json")) return "application/json";
  return "application/octet-stream";
}

void set_json(httplib::Response& res, int status, const format::Json& j) {
  res.status = status;
  res.set_content(j.dump(-1, ' ', false, format::Json::error_handler_t::replace), "application/json");
}

}  // namespace

void send_error(httplib::Response& res, int status, const std::string& message, const std::string& hint) {
  set_json(res, status, {{"error", message}, {"hint", hint}});
}

void send_json(httplib::Response& res, const format::Json& j) { set_json(res, 200, j); }

std::string new_token() {
  std::array<unsigned char, 32> bytes{};
  int fd = ::open("/dev/urandom", O_RDONLY | O_CLOEXEC);
  bool ok = fd >= 0 && ::read(fd, bytes.data(), bytes.size()) == static_cast<ssize_t>(bytes.size());
  if (fd >= 0) ::close(fd);
  if (!ok) return "";
  std::string out;
  char buf[3];
  for (unsigned char b : bytes) {
    std::snprintf(buf, sizeof buf, "%02x", b);
    out += buf;
  }
  return out;
}

struct Workbench::Impl {
  ServeOptions options;
  Jobs jobs;  // before the server: its handlers use the jobs, so it goes first
  httplib::Server server;
  std::thread thread;
  int port = 0;
  std::atomic<bool> stopped{false};  // the listening loop ended (or never began: a bind error)

  bool own_host(const std::string& host) const {
    return host == "127.0.0.1:" + std::to_string(port) || host == "localhost:" + std::to_string(port);
  }
  bool own_origin(const std::string& origin) const {
    return origin == "http://127.0.0.1:" + std::to_string(port) || origin == "http://localhost:" + std::to_string(port);
  }

  // Before any route: the Host, the token, and for a POST its Origin and body. Handled: refused.
  httplib::Server::HandlerResponse guard(const httplib::Request& req, httplib::Response& res) {
    res.set_header("X-Content-Type-Options", "nosniff");
    res.set_header("X-Frame-Options", "DENY");
    res.set_header("Referrer-Policy", "no-referrer");
    res.set_header("Cache-Control", "no-store");
    res.set_header("Content-Security-Policy",
                   "default-src 'self'; img-src 'self' data: blob:; style-src 'self' 'unsafe-inline'; object-src 'none'; "
                   "frame-ancestors 'none'; base-uri 'none'; form-action 'self'");
    if (!own_host(req.get_header_value("Host"))) {
      send_error(res, 403, "this server answers only to 127.0.0.1:" + std::to_string(port),
                 "open the URL skl serve printed");
      return httplib::Server::HandlerResponse::Handled;
    }
    const std::string& token = options.token;
    std::string given = req.get_header_value("X-Skl-Token");
    if (given.empty()) given = cookie_value(req, k_cookie);
    bool by_query = false;
    if (given.empty() && req.has_param("token")) given = req.get_param_value("token"), by_query = true;
    if (!equal_time(given, token)) {
      send_error(res, 401, given.empty() ? "this workbench needs its access token" : "wrong access token",
                 "open the URL skl serve printed (it carries the token)");
      return httplib::Server::HandlerResponse::Handled;
    }
    if (by_query) {
      // The token becomes a cookie the page's own requests carry; a page is reloaded without it,
      // so it stays out of the history and of what the page could leak.
      res.set_header("Set-Cookie", std::string(k_cookie) + "=" + token + "; HttpOnly; SameSite=Strict; Path=/");
      if (req.method == "GET" && req.path.rfind("/api/", 0) != 0) {
        res.status = 303;
        res.set_header("Location", req.path);
        return httplib::Server::HandlerResponse::Handled;
      }
    }
    if (req.method == "POST") {
      std::string origin = req.get_header_value("Origin");
      if (!own_origin(origin)) {
        send_error(res, 403,
                   origin.empty() ? "a change needs the Origin header of the workbench's page"
                                  : "a change from another site (" + origin + ") is refused",
                   "make changes from the workbench's own page");
        return httplib::Server::HandlerResponse::Handled;
      }
      std::string type = req.get_header_value("Content-Type");
      if (type.rfind("application/json", 0) != 0) {
        send_error(res, 415, "a change is sent as JSON (Content-Type: application/json)", "");
        return httplib::Server::HandlerResponse::Handled;
      }
    } else if (req.method != "GET" && req.method != "HEAD") {
      send_error(res, 405, req.method + " is not served here", "use GET to read, POST to change");
      return httplib::Server::HandlerResponse::Handled;
    }
    return httplib::Server::HandlerResponse::Unhandled;
  }

  void routes() {
    server.set_payload_max_length(k_max_body);
    // SO_REUSEADDR only: the library's default also sets SO_REUSEPORT, with which a second
    // server would share the port of the first instead of failing to bind it.
    server.set_socket_options([](socket_t sock) {
      int yes = 1;
      setsockopt(sock, SOL_SOCKET, SO_REUSEADDR, reinterpret_cast<const char*>(&yes), sizeof yes);
    });
    // Answers go out at once: without it a response written in two parts (headers, body) waits
    // for the browser's delayed acknowledgement, some 40 ms per request (bench/web).
    server.set_tcp_nodelay(true);
    // A thread per open connection: a browser keeps up to six alive per page and an event stream
    // holds one for as long as its job runs; the library's default of eight made a page's scripts
    // wait for a free thread.
    server.new_task_queue = [] { return new httplib::ThreadPool(32); };
    server.set_pre_routing_handler([this](const httplib::Request& req, httplib::Response& res) {
      // Nothing is compressed: Debian's library compresses every text answer with brotli when the
      // browser accepts it, which took 1.2 s for three.min.js (bench/web) to save nothing on a
      // loopback connection. The request object is the server's own, not a constant.
      const_cast<httplib::Request&>(req).headers.erase("Accept-Encoding");
      return guard(req, res);
    });
    // Static files: the page and its scripts, compiled in.
    auto asset = [](const std::string& name, httplib::Response& res) {
      auto base = [](std::string_view p) { return p.substr(p.rfind('/') + 1); };
      for (const auto* list : {&assets(), &vendor_assets()})
        for (const auto& f : *list)
          if (base(f.name) == name) {
            res.set_content(std::string(f.content), mime_of(name));
            return true;
          }
      return false;
    };
    server.Get("/", [asset](const httplib::Request&, httplib::Response& res) { asset("index.html", res); });
    server.Get(R"(/assets/([A-Za-z0-9_.-]+))", [asset](const httplib::Request& req, httplib::Response& res) {
      if (!asset(req.matches[1], res)) send_error(res, 404, "no asset " + std::string(req.matches[1]), "");
    });
    install_routes(server, options, jobs);
    server.set_error_handler([](const httplib::Request& req, httplib::Response& res) {
      if (!res.body.empty()) return;
      if (res.status == 404) send_error(res, 404, "nothing at " + req.path, "the API is listed in docs/WORKBENCH.md");
      else if (res.status == 413) send_error(res, 413, "the request is larger than 3 MB", "");
      else if (res.status >= 400) send_error(res, res.status, "the request was refused (" + std::to_string(res.status) + ")", "");
    });
    server.set_exception_handler([this](const httplib::Request& req, httplib::Response& res, std::exception_ptr ep) {
      std::string what = "unknown error";
      try {
        std::rethrow_exception(ep);
      } catch (const std::exception& e) {
        what = e.what();
      } catch (...) {
      }
      if (options.log) options.log(req.method + " " + req.path + ": " + what);
      send_error(res, 500, "the workbench failed: " + what, "");
    });
  }
};

Workbench::Workbench(std::unique_ptr<Impl> impl) : m_impl(std::move(impl)) {}
Workbench::~Workbench() { stop(); }

Result<std::unique_ptr<Workbench>> Workbench::start(ServeOptions options) {
  // The repository must open now: a wrong directory is the command's error, not every page's.
  SKL_TRY(engine::Repo repo, engine::Repo::open(options.repo_dir, options.op));
  options.repo_dir = repo.workdir();
  if (options.token.empty()) options.token = new_token();
  if (options.token.size() < 32) return Error::environment("cannot make an access token (no /dev/urandom?)");
  auto impl = std::make_unique<Impl>();
  impl->options = std::move(options);
  impl->routes();
  Impl& i = *impl;
  if (i.options.port == 0) {
    i.port = i.server.bind_to_any_port("127.0.0.1");
    if (i.port <= 0) return Error::environment("cannot listen on 127.0.0.1");
  } else {
    i.port = i.options.port;
    if (!i.server.bind_to_port("127.0.0.1", i.port))
      return Error::environment("cannot listen on 127.0.0.1:" + std::to_string(i.port) + " (in use?)",
                                "choose another port with --port N, or let skl choose with --port 0");
  }
  i.thread = std::thread([&i] {
    i.server.listen_after_bind();
    i.stopped = true;
  });
  // Serving before returning: a stop() that came before the listening loop began would find
  // nothing to stop, and the loop would then run on (and the join wait) for ever.
  for (int k = 0; k < 5000 && !i.server.is_running() && !i.stopped; ++k) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  return std::unique_ptr<Workbench>(new Workbench(std::move(impl)));
}

int Workbench::port() const { return m_impl->port; }
const std::string& Workbench::token() const { return m_impl->options.token; }
std::string Workbench::url() const { return "http://127.0.0.1:" + std::to_string(m_impl->port) + "/?token=" + m_impl->options.token; }

void Workbench::stop() {
  if (!m_impl) return;
  m_impl->jobs.shutdown();  // a running job is cancelled; event streams end
  m_impl->server.stop();
  if (m_impl->thread.joinable()) m_impl->thread.join();
}

}  // namespace skl::web
