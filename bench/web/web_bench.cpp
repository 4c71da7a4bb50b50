// bench/web: the workbench's page loads (README.md). For each page (library, a teaching session,
// history) the requests the page makes when it loads — the HTML, its scripts and styles, its
// JSON — are made in turn on one keep-alive connection, ROUNDS times, against:
//   skl      `skl serve`'s server on the repository: the guard, the routes, the engine calls;
//   httplib  a bare cpp-httplib server answering the same requests with the same bytes, recorded
//            from skl's answers (no engine work, no guard);
//   civetweb a bare civetweb server answering the same, recorded bytes.
// The last two do the same work, so their figures compare the two HTTP libraries; skl against
// them shows what the engine work and the guard add. With --hold the recorded civetweb server
// and skl's stay up and their URLs are printed, for page_load.py's browser loads, until stdin
// closes.
//
//   web_bench REPO [ROUNDS] [--hold]
#include <civetweb.h>
#include <httplib.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <iostream>
#include <map>
#include <string>
#include <vector>

#include "engine/repo.h"
#include "engine/teach.h"
#include "web/server.h"

namespace {

struct Answer {
  int status = 200;
  std::string type, body;
  std::vector<std::pair<std::string, std::string>> headers;  // skl's security and cache headers, sent by the peers too
};
const char* const k_copied[] = {"Cache-Control", "Content-Security-Policy", "X-Content-Type-Options", "X-Frame-Options",
                                "Referrer-Policy"};
using Recorded = std::map<std::string, Answer>;  // request target → what skl answered

struct Page {
  std::string name;
  std::vector<std::string> targets;
};

double ms_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

// One page load: every request of the page in turn; false when one failed.
bool load(httplib::Client& c, const Page& p, const httplib::Headers& h, Recorded* record) {
  for (const auto& t : p.targets) {
    auto r = c.Get(t.c_str(), h);
    if (!r || r->status != 200) {
      std::fprintf(stderr, "%s: %s answered %d\n", p.name.c_str(), t.c_str(), r ? r->status : -1);
      return false;
    }
    if (record) {
      Answer a{r->status, r->get_header_value("Content-Type"), r->body, {}};
      for (const char* h : k_copied)
        if (r->has_header(h)) a.headers.emplace_back(h, r->get_header_value(h));
      (*record)[t] = std::move(a);
    }
  }
  return true;
}

struct Figure {
  double median = 0, p95 = 0;
  size_t bytes = 0;
};

Figure measure(const std::string& host, int port, const Page& p, const httplib::Headers& h, int rounds) {
  httplib::Client c(host, port);
  c.set_keep_alive(true);
  c.set_tcp_nodelay(true);  // as browsers do
  load(c, p, h, nullptr);  // warm: connection, caches
  std::vector<double> t;
  for (int i = 0; i < rounds; ++i) {
    auto t0 = std::chrono::steady_clock::now();
    if (!load(c, p, h, nullptr)) return {};
    t.push_back(ms_since(t0));
  }
  std::sort(t.begin(), t.end());
  return {t[t.size() / 2], t[std::min(t.size() - 1, t.size() * 95 / 100)], 0};
}

// ---- the peers: the recorded answers, by request target ----

int civet_handler(struct mg_connection* conn, void* data) {
  const auto& rec = *static_cast<const Recorded*>(data);
  const mg_request_info* ri = mg_get_request_info(conn);
  std::string target = ri->local_uri_raw ? ri->local_uri_raw : "";
  if (ri->query_string) target += std::string("?") + ri->query_string;
  auto it = rec.find(target);
  if (it == rec.end()) {
    mg_send_http_error(conn, 404, "not recorded: %s", target.c_str());
    return 404;
  }
  const Answer& a = it->second;
  mg_response_header_start(conn, 200);
  mg_response_header_add(conn, "Content-Type", a.type.c_str(), -1);
  mg_response_header_add(conn, "Content-Length", std::to_string(a.body.size()).c_str(), -1);
  for (const auto& [k, v] : a.headers) mg_response_header_add(conn, k.c_str(), v.c_str(), -1);
  mg_response_header_send(conn);
  mg_write(conn, a.body.data(), a.body.size());
  return 200;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: web_bench REPO [ROUNDS] [--hold]\n");
    return 2;
  }
  std::string repo_dir = argv[1];
  int rounds = 100;
  bool hold = false;
  for (int i = 2; i < argc; ++i) {
    std::string a = argv[i];
    if (a == "--hold") hold = true;
    else rounds = std::max(5, std::atoi(argv[i]));
  }
  auto repo = skl::engine::Repo::open(repo_dir, {});
  if (!repo) return std::fprintf(stderr, "%s\n", repo.error().message.c_str()), 2;
  auto sessions = skl::engine::list_sessions(*repo);
  if (!sessions || sessions->empty()) return std::fprintf(stderr, "the repository has no teaching session (use skl demo DIR)\n"), 2;
  auto most = std::max_element(sessions->begin(), sessions->end(), [](const auto& a, const auto& b) { return a.turns < b.turns; });
  auto s = skl::engine::load_session(*repo, most->id);
  if (!s) return std::fprintf(stderr, "%s\n", s.error().message.c_str()), 2;
  const auto& last = s->turns.back();

  skl::web::ServeOptions o;
  o.repo_dir = repo_dir;
  auto wb = skl::web::Workbench::start(o);
  if (!wb) return std::fprintf(stderr, "%s\n", wb.error().message.c_str()), 3;
  httplib::Headers auth = {{"X-Skl-Token", (*wb)->token()}};

  // What the page (web/assets/app.js) asks for when it loads each view.
  // three.js is loaded by the views that play a rollout back.
  std::vector<std::string> shell = {"/", "/assets/style.css", "/assets/highlight.min.js", "/assets/app.js", "/api/state"};
  auto page = [&](const std::string& name, std::vector<std::string> api) {
    Page p{name, shell};
    p.targets.insert(p.targets.end(), api.begin(), api.end());
    return p;
  };
  std::string playback = "/api/turn-file?id=" + s->id + "&turn=" + std::to_string(last.number) + "&candidate=" +
                         std::to_string(last.chosen) + "&of=" + std::to_string(last.candidates.size()) + "&file=playback.json";
  std::vector<Page> pages = {page("library", {"/api/library"}),
                             page("session", {"/api/session?id=" + s->id, "/assets/three.min.js", "/assets/OrbitControls.js", playback}),
                             page("history", {"/api/history", "/api/branches"})};

  // Record skl's answers: the peers serve exactly these bytes.
  Recorded rec;
  {
    httplib::Client c("127.0.0.1", (*wb)->port());
    for (const auto& p : pages)
      if (!load(c, p, auth, &rec)) return 1;
  }
  size_t total_bytes = 0;
  for (const auto& [t, a] : rec) total_bytes += a.body.size();

  httplib::Server bare;
  bare.set_tcp_nodelay(true);  // as skl's server (web/server.cpp)
  bare.Get(".*", [&rec](const httplib::Request& req, httplib::Response& res) {
    auto it = rec.find(req.target);
    if (it == rec.end()) {
      res.status = 404;
      return;
    }
    for (const auto& [k, v] : it->second.headers) res.set_header(k.c_str(), v);
    res.set_content(it->second.body, it->second.type.c_str());
  });
  int bare_port = bare.bind_to_any_port("127.0.0.1");
  std::thread bare_thread([&] { bare.listen_after_bind(); });
  while (!bare.is_running()) std::this_thread::sleep_for(std::chrono::milliseconds(1));

  mg_init_library(0);
  const char* options[] = {"listening_ports", "127.0.0.1:0", "num_threads", "8", "enable_keep_alive", "yes", "tcp_nodelay", "1", nullptr};
  mg_callbacks cb{};
  mg_context* civet = mg_start(&cb, nullptr, options);
  if (!civet) return std::fprintf(stderr, "civetweb did not start\n"), 3;
  mg_set_request_handler(civet, "/", civet_handler, &rec);
  mg_server_port ports[2];
  if (mg_get_server_ports(civet, 2, ports) < 1) return std::fprintf(stderr, "civetweb has no port\n"), 3;
  int civet_port = ports[0].port;

  if (hold) {
    std::printf("skl %s\ncivetweb http://127.0.0.1:%d/\n", (*wb)->url().c_str(), civet_port);
    std::fflush(stdout);
    std::string line;
    while (std::getline(std::cin, line)) {
    }
  } else {
    std::printf("web_bench: %s, session %s (%zu turns), %d rounds per page, %zu distinct answers, %zu bytes in all\n",
                repo_dir.c_str(), s->id.c_str(), s->turns.size(), rounds, rec.size(), total_bytes);
    std::printf("one page load = its requests in turn on one keep-alive connection; milliseconds\n\n");
    std::printf("%-8s %8s %7s %7s %7s %7s %7s %7s   %s\n", "page", "requests", "skl p50", "p95", "httplib", "p95", "civet", "p95",
                "skl / httplib, httplib / civetweb (p50)");
    for (const auto& p : pages) {
      Figure a = measure("127.0.0.1", (*wb)->port(), p, auth, rounds);
      Figure b = measure("127.0.0.1", bare_port, p, {}, rounds);
      Figure c = measure("127.0.0.1", civet_port, p, {}, rounds);
      std::printf("%-8s %8zu %7.2f %7.2f %7.2f %7.2f %7.2f %7.2f   %.1f, %.2f\n", p.name.c_str(), p.targets.size(), a.median, a.p95,
                  b.median, b.p95, c.median, c.p95, b.median > 0 ? a.median / b.median : 0, c.median > 0 ? b.median / c.median : 0);
    }
  }
  mg_stop(civet);
  mg_exit_library();
  bare.stop();
  bare_thread.join();
  (*wb)->stop();
  return 0;
}
