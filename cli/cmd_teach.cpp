// skl teach SKILL --task TEXT --scene SCENE and the turns of a session: correct, retry, hint,
// rerun, back, pick, accept, abandon (SPEC §8). In a terminal teach runs an interactive loop;
// every choice is also a subcommand acting on the current session.
#include <poll.h>
#include <termios.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <condition_variable>
#include <csignal>
#include <cstdio>
#include <functional>
#include <iostream>
#include <iterator>
#include <mutex>
#include <thread>

#include "cli/choice.h"
#include "cli/commands.h"
#include "cli/common.h"
#include "cli/rollout.h"
#include "cli/settings.h"
#include "cli/teaching.h"
#include "engine/files.h"
#include "engine/teach.h"
#include "repo_format/json_io.h"
#include "runtime/runtime.h"

namespace skl::cli {
namespace {

struct TeachOptions {
  std::string skill, task, scene, text, file, task_file;
  int candidates = 1, turn = 0, bug_fix = 1;
  std::uint64_t seed = 0;
  bool json = false, no_input = false, force = false;
};

void on_sigint(int) { engine::llm_interrupt_flag().store(true); }

// Everything a turn needs, started once per command: the LLM client (when configured), the
// runtime, where pictures go.
struct Context {
  std::optional<engine::LlmClient> llm;
  std::optional<runtime::Runtime> rt;
  engine::TeachContext ctx;
};

Result<std::unique_ptr<Context>> make_context(engine::Repo& repo, const TeachOptions& o, bool need_llm) {
  auto c = std::make_unique<Context>();
  if (need_llm) {
    SKL_TRY(engine::LlmConfig config, llm_config());
    SKL_TRY(engine::LlmClient client, engine::LlmClient::create(config));
    c->llm.emplace(std::move(client));
    c->ctx.llm = &*c->llm;
  }
  SKL_TRY(runtime::Runtime rt, runtime::Runtime::start());
  c->rt.emplace(std::move(rt));
  c->ctx.runtime = &*c->rt;
  c->ctx.candidates = o.candidates;
  c->ctx.bug_fix_attempts = o.bug_fix;
  engine::ensure_skl_dir(repo.workdir());
  c->ctx.pictures_dir = repo.workdir() + engine::k_session_pictures;
  // Ctrl-C (on_sigint) stops the turn wherever it is: the LLM call, a rollout, the earlier tasks.
  c->ctx.cancel = &engine::llm_interrupt_flag();
  c->ctx.progress = [json = o.json](const std::string& s) {
    if (!json) note(s);
  };
  return c;
}

std::string indent(const std::string& text, const std::string& pad) {
  std::string out;
  for (size_t start = 0; start < text.size();) {
    size_t nl = text.find('\n', start);
    out += pad + text.substr(start, nl == std::string::npos ? std::string::npos : nl - start) + "\n";
    if (nl == std::string::npos) break;
    start = nl + 1;
  }
  return out;
}

std::string shown(const engine::Repo& repo, const std::string& p) {
  std::string w = repo.workdir();
  return p.starts_with(w) ? p.substr(w.size()) : p;
}

std::string prior_line(const engine::PriorResult& p) {
  return "  " + p.result + "  " + p.skill + "  " + p.task + "  " + p.instruction + (p.result == "PASS" ? "" : "\n        " + p.reason) + "\n";
}

std::string prior_summary(const std::vector<engine::PriorResult>& prior) {
  if (prior.empty()) return "earlier tasks: none yet\n";
  int pass = 0;
  for (const auto& p : prior) pass += p.result == "PASS";
  return "earlier tasks with this version: " + std::to_string(pass) + " of " + std::to_string(prior.size()) + " pass\n";
}

// The turn as printed; `running`: its earlier tasks are still being re-run (the interactive loop
// shows the turn first and their results as they arrive).
std::string turn_text(engine::Repo& repo, const engine::Session& s, bool running = false) {
  const engine::Turn& t = s.turns.back();
  std::string x = "session " + s.id + ", turn " + std::to_string(t.number) + " (" + t.event + ")" +
                  (t.commit.empty() ? "" : " at " + short_oid(t.commit, 7)) + "\n";
  x += "skill: " + s.skill + "\ntask: " + s.instruction + "\n";
  if (!t.text.empty() && t.event != "generate") x += "you said: " + t.text + "\n";
  for (size_t i = 0; i < t.candidates.size(); ++i) {
    const engine::Candidate& c = t.candidates[i];
    if (t.candidates.size() > 1)
      x += "\ncandidate " + std::to_string(i + 1) + (static_cast<int>(i) == t.chosen ? " (chosen)" : "") + ":\n";
    else
      x += "\nwhat the robot did:\n";
    if (!c.bug_fix.empty()) x += "  (" + c.bug_fix + ")\n";
    if (c.rollout.account.empty()) x += "  nothing moved\n";
    for (const auto& a : c.rollout.account) x += "  " + a + "\n";
    for (const auto& m : c.rollout.messages) x += "  robot says: " + m + "\n";
    for (const auto& w : c.rollout.warnings) x += "  warning: " + w + "\n";
    if (!c.rollout.ok) x += indent("error: " + c.rollout.error, "  ");
    if (c.rollout.pictures.size() == 3)
      x += "  pictures: " + shown(repo, c.rollout.pictures[0]) + ", " + shown(repo, c.rollout.pictures[1]) + ", " +
           shown(repo, c.rollout.pictures[2]) + "\n";
  }
  // The code diff against the attempt this one continued from.
  const engine::Candidate& cur = t.current();
  std::string now = cur.skill_source + "\n# task\n" + cur.task_code;
  if (t.continues > 0) {
    const engine::Candidate& prev = s.turns[static_cast<size_t>(t.continues - 1)].current();
    std::string d = engine::text_diff(prev.skill_source + "\n# task\n" + prev.task_code, now, "attempt.py");
    x += d.empty() ? "\ncode: the same as turn " + std::to_string(t.continues) + "\n"
                   : "\ncode, against turn " + std::to_string(t.continues) + ":\n" + indent(d, "  ");
  } else {
    x += "\ncode:\n" + indent(now, "  ");
  }
  if (running) return x + "\nearlier tasks with this version: running…\n";
  x += "\n" + prior_summary(t.prior);
  for (const auto& p : t.prior) x += prior_line(p);
  return x;
}

format::Json session_json(const engine::Session& s) {
  format::Json turns = format::Json::array();
  for (const auto& t : s.turns) {
    format::Json cands = format::Json::array();
    for (const auto& c : t.candidates)
      cands.push_back({{"skill_source", c.skill_source}, {"task_code", c.task_code}, {"ok", c.rollout.ok}, {"error", c.rollout.error},
                       {"account", c.rollout.account}, {"pictures", c.rollout.pictures}, {"bug_fix", c.bug_fix}});
    format::Json prior = format::Json::array();
    for (const auto& p : t.prior) prior.push_back({{"task", p.task}, {"skill", p.skill}, {"result", p.result}, {"reason", p.reason}});
    turns.push_back({{"turn", t.number}, {"event", t.event}, {"text", t.text}, {"continues", t.continues}, {"chosen", t.chosen + 1},
                     {"commit", t.commit}, {"candidates", cands}, {"prior", prior}});
  }
  return {{"session", s.id}, {"skill", s.skill}, {"instruction", s.instruction}, {"status", s.status},
          {"branch", s.branch}, {"ref", s.ref()}, {"turns", turns}};
}

int show_session(engine::Repo& repo, const engine::Session& s, bool json) {
  if (json) out_json(session_json(s));
  else out(turn_text(repo, s));
  return 0;
}

using TurnFn = std::function<Result<engine::Session>()>;
int interactive(engine::Repo& repo, Context& c, TurnFn first);

template <typename F>
int turn_command(const TeachOptions& o, bool need_llm, F f) {
  auto repo = open_repo();
  if (!repo) return report(repo.error());
  auto c = make_context(*repo, o, need_llm);
  if (!c) return report(c.error());
  std::signal(SIGINT, on_sigint);
  auto s = f(*repo, (*c)->ctx);
  std::signal(SIGINT, SIG_DFL);
  if (!s) {
    Error e = s.error();
    if (e.hint.empty()) e.hint = "the session is unchanged; 'skl status' shows it";
    return report(e);
  }
  print_warnings(*repo);
  return show_session(*repo, *s, o.json);
}

int run_teach(const TeachOptions& o) {
  auto repo = open_repo();
  if (!repo) return report(repo.error());
  auto scene = scene_arg(o.scene, &*repo, o.seed);
  if (!scene) return report(scene.error());
  auto c = make_context(*repo, o, true);
  if (!c) return report(c.error());
  std::signal(SIGINT, on_sigint);
  auto su = setup_words_scene(*scene, (*c)->ctx, o.scene, o.task, o.seed, o.json);
  if (!su) {
    std::signal(SIGINT, SIG_DFL);
    return report(su.error());
  }
  std::optional<engine::SceneSetup> setup = std::move(*su);
  std::signal(SIGINT, SIG_DFL);
  if (!o.no_input && !o.json && ::isatty(0) && ::isatty(1)) {
    engine::Repo& r = *repo;
    Context& cx = **c;
    const engine::SceneSetup* su = setup ? &*setup : nullptr;
    return interactive(r, cx, [&r, &cx, &o, sc = scene->scene, su] {
      return engine::start_session(r, cx.ctx, o.skill, o.task, sc, o.seed, su);
    });
  }
  std::signal(SIGINT, on_sigint);
  auto s = engine::start_session(*repo, (*c)->ctx, o.skill, o.task, scene->scene, o.seed, setup ? &*setup : nullptr);
  std::signal(SIGINT, SIG_DFL);
  if (!s) return report(s.error());
  print_warnings(*repo);
  show_session(*repo, *s, o.json);
  if (!o.json) note("session " + s->id + " is open: 'skl accept', 'skl correct TEXT', 'skl retry', 'skl back N', 'skl abandon'");
  return 0;
}

// ---- a turn in the background ----

// One engine turn on a worker thread, for the interactive loop: the turn is shown as soon as its
// rollouts are done, its earlier tasks' results are printed as they arrive while the prompt waits
// for a key, and a choice made before they are all in waits for them (the engine commits the turn,
// with those results, only then; a kill at any moment leaves the session as it was). Only this
// object's thread touches the repository and the runtime until finish() returns.
class BackgroundTurn {
 public:
  BackgroundTurn(engine::TeachContext& ctx, std::function<Result<engine::Session>()> f) : m_ctx(ctx), m_progress(ctx.progress) {
    ctx.on_rollouts = [this](const engine::Session& s, const engine::Turn& t) {
      engine::Session preview = s;
      preview.turns.push_back(t);
      std::lock_guard<std::mutex> l(m_mutex);
      m_preview = std::move(preview);
      m_shown = true;
      m_cv.notify_all();
    };
    ctx.on_prior = [this](const engine::PriorResult& p) {
      std::lock_guard<std::mutex> l(m_mutex);
      m_arrived.push_back(p);
      m_cv.notify_all();
    };
    // Once the turn is on the screen, progress lines would only break into the prompt.
    ctx.progress = [this](const std::string& line) {
      bool shown;
      {
        std::lock_guard<std::mutex> l(m_mutex);
        shown = m_shown;
      }
      if (!shown && m_progress) m_progress(line);
    };
    m_thread = std::thread([this, f = std::move(f)] {
      Result<engine::Session> r = Error::failed("the turn did not run");
      try {
        r = f();
      } catch (const std::exception& e) {
        r = Error::failed(std::string("the turn failed: ") + e.what());
      }
      std::lock_guard<std::mutex> l(m_mutex);
      m_result.emplace(std::move(r));
      m_cv.notify_all();
    });
  }
  ~BackgroundTurn() { join(); }
  BackgroundTurn(const BackgroundTurn&) = delete;
  BackgroundTurn& operator=(const BackgroundTurn&) = delete;

  // Waits until the turn can be shown or has ended; the preview when it can be shown.
  std::optional<engine::Session> wait_shown() {
    std::unique_lock<std::mutex> l(m_mutex);
    m_cv.wait(l, [&] { return m_shown || m_result; });
    return m_shown ? m_preview : std::nullopt;
  }
  bool ended() {
    std::lock_guard<std::mutex> l(m_mutex);
    return m_result.has_value();
  }
  // What arrived since the last call, as text for stdout: results, then (once ended) the summary
  // and the turn's commit.
  std::string take_text() {
    std::lock_guard<std::mutex> l(m_mutex);
    std::string x;
    for (const auto& p : m_arrived) {
      x += prior_line(p);
      m_printed.push_back(p.task);
    }
    m_arrived.clear();
    if (m_result && !m_summarised && m_shown) {
      m_summarised = true;
      if (*m_result) {
        const engine::Turn& t = (*m_result)->turns.back();
        for (const auto& p : t.prior)  // anything not reported as it arrived (a run that failed as a whole)
          if (std::find(m_printed.begin(), m_printed.end(), p.task) == m_printed.end() || p.task.empty()) x += prior_line(p);
        x += prior_summary(t.prior) + "turn " + std::to_string(t.number) + " recorded at " + short_oid(t.commit, 7) + "\n";
      }
    }
    return x;
  }
  // Waits for the end, printing what arrives; the turn's result.
  Result<engine::Session> finish() {
    for (;;) {
      {
        std::unique_lock<std::mutex> l(m_mutex);
        m_cv.wait(l, [&] { return !m_arrived.empty() || m_result; });
      }
      bool done = ended();
      std::string x = take_text();
      if (!x.empty()) {
        out(x);
        std::fflush(stdout);
      }
      if (done) break;
    }
    join();
    return std::move(*m_result);
  }

 private:
  void join() {
    if (m_thread.joinable()) m_thread.join();
    m_ctx.on_rollouts = nullptr;
    m_ctx.on_prior = nullptr;
    m_ctx.progress = m_progress;
  }
  engine::TeachContext& m_ctx;
  std::function<void(const std::string&)> m_progress;
  std::mutex m_mutex;
  std::condition_variable m_cv;
  bool m_shown = false, m_summarised = false;
  std::optional<engine::Session> m_preview;
  std::vector<engine::PriorResult> m_arrived;
  std::vector<std::string> m_printed;
  std::optional<Result<engine::Session>> m_result;
  std::thread m_thread;
};

// ---- the interactive loop's input ----

// Non-canonical input for single-key choices: no line editing, no echo. The terminal's settings
// are put back by the destructor (every return, every exception) and, should a signal end skl
// while a key is awaited (Ctrl-C keeps working), by a handler that restores them first and then
// lets the signal take its default course.
struct termios g_saved_termios;
volatile std::sig_atomic_t g_saved_fd = -1;
constexpr int k_fatal_signals[] = {SIGINT, SIGTERM, SIGHUP, SIGQUIT};

extern "C" void restore_terminal_and_reraise(int sig) {
  if (g_saved_fd >= 0) ::tcsetattr(g_saved_fd, TCSANOW, &g_saved_termios);
  std::signal(sig, SIG_DFL);
  std::raise(sig);
}

class KeyMode {
 public:
  explicit KeyMode(int fd) : m_fd(fd) {
    if (::tcgetattr(fd, &g_saved_termios) != 0) return;
    struct sigaction sa {};
    sa.sa_handler = restore_terminal_and_reraise;
    sigemptyset(&sa.sa_mask);
    for (size_t i = 0; i < std::size(k_fatal_signals); ++i) ::sigaction(k_fatal_signals[i], &sa, &m_old[i]);
    g_saved_fd = fd;
    struct termios raw = g_saved_termios;
    raw.c_lflag &= static_cast<tcflag_t>(~(ICANON | ECHO));
    raw.c_cc[VMIN] = 1;
    raw.c_cc[VTIME] = 0;
    m_on = ::tcsetattr(fd, TCSANOW, &raw) == 0;
    if (!m_on) restore();
  }
  ~KeyMode() { restore(); }
  KeyMode(const KeyMode&) = delete;
  KeyMode& operator=(const KeyMode&) = delete;
  bool on() const { return m_on; }

 private:
  void restore() {
    if (g_saved_fd < 0) return;
    ::tcsetattr(m_fd, TCSANOW, &g_saved_termios);
    g_saved_fd = -1;
    for (size_t i = 0; i < std::size(k_fatal_signals); ++i) ::sigaction(k_fatal_signals[i], &m_old[i], nullptr);
  }
  int m_fd;
  bool m_on = false;
  struct sigaction m_old[std::size(k_fatal_signals)] {};
};

// One byte from fd; -1 at end of input.
int read_byte(int fd) {
  for (;;) {
    unsigned char ch = 0;
    ssize_t n = ::read(fd, &ch, 1);
    if (n == 1) return ch;
    if (n < 0 && errno == EINTR) continue;
    return -1;
  }
}

// The rest of an escape sequence (an arrow key sends ESC [ A): whatever is already waiting.
void drain_pending(int fd) {
  struct pollfd p {fd, POLLIN, 0};
  while (::poll(&p, 1, 20) == 1 && (p.revents & POLLIN)) {
    unsigned char buf[16];
    if (::read(fd, buf, sizeof buf) <= 0) break;
  }
}

bool stdin_is_terminal() {
  struct termios t;
  return ::isatty(0) && ::tcgetattr(0, &t) == 0;
}

// The next choice: one key on a terminal (non-canonical, restored before returning), else one
// line as before ("c leave a 1 cm gap"). A choice that needs words or a number asks for them on
// a line of their own.
LineChoice read_choice(BackgroundTurn* pending) {
  if (!stdin_is_terminal()) {
    if (pending) {  // no key to wait for in parallel: the turn's results first
      if (!pending->ended()) note("waiting for the earlier tasks…");
      while (!pending->ended()) {
        std::string x = pending->take_text();
        if (!x.empty()) out(x);
        std::this_thread::sleep_for(std::chrono::milliseconds(50));
      }
      std::string x = pending->take_text();
      if (!x.empty()) out(x);
      std::fflush(stdout);
    }
    std::fprintf(stderr, "%s > ", choices_line());
    std::fflush(stderr);
    std::string line;
    if (!std::getline(std::cin, line)) return {Choice::quit, ""};
    return choice_for_line(line);
  }
  for (;;) {
    std::fprintf(stderr, "%s > ", choices_line());
    std::fflush(stderr);
    int key;
    {
      KeyMode raw(0);
      // While the key is awaited, what the background turn reports is printed above the prompt.
      struct pollfd pfd {0, POLLIN, 0};
      while (pending && ::poll(&pfd, 1, 100) == 0) {
        std::string x = pending->take_text();
        if (x.empty()) continue;
        std::fprintf(stderr, "\r\033[K");
        std::fflush(stderr);
        out(x);
        std::fflush(stdout);
        std::fprintf(stderr, "%s > ", choices_line());
        std::fflush(stderr);
      }
      key = read_byte(0);
      if (key == 27) drain_pending(0);
    }
    Choice ch = choice_for_key(key);
    std::fprintf(stderr, "%s\n", key >= 32 && key < 127 ? std::string(1, static_cast<char>(key)).c_str() : "");
    if (ch == Choice::none) continue;
    if (ch == Choice::help) {
      std::fputs(choices_help(), stderr);
      continue;
    }
    if (ch == Choice::unknown) {
      std::fprintf(stderr, "no choice for that key ('?' lists them)\n");
      continue;
    }
    return {ch, "", true};
  }
}

// The words or the number a choice needs, read as a line (canonical mode, with echo and editing).
std::string read_arg(const LineChoice& lc) {
  ChoiceArg kind = arg_of(lc.choice);
  // A line such as "x" gives no reason; only a key asks for one.
  if (!lc.arg.empty() || kind == ChoiceArg::none || (kind == ChoiceArg::optional_text && !lc.key)) return lc.arg;
  std::fprintf(stderr, "%s: ", arg_prompt(lc.choice));
  std::fflush(stderr);
  std::string a;
  if (!std::getline(std::cin, a)) return "";
  a.erase(0, a.find_first_not_of(" \t"));
  return a;
}

int interactive(engine::Repo& repo, Context& c, TurnFn first) {
  std::optional<engine::Session> s;
  std::unique_ptr<BackgroundTurn> pending = std::make_unique<BackgroundTurn>(c.ctx, std::move(first));
  // The pending turn's end: its session, or its error reported (the choice made meanwhile is
  // dropped, since the turn it was made on was not recorded).
  int failed_rc = 1;
  auto settle = [&]() -> bool {
    if (!pending) return true;
    if (!pending->ended()) note("waiting for the earlier tasks…");
    auto r = pending->finish();
    pending.reset();
    if (!r) {
      failed_rc = report(r.error());
      // An interrupted turn may have left a rollout running in the runtime: a fresh one stops it
      // (the old one's end) and answers the next turn.
      if (r.error().message == "interrupted") {
        c.ctx.runtime = nullptr;
        c.rt.reset();
        auto rt = runtime::Runtime::start();
        if (!rt) {
          failed_rc = report(rt.error());
          s.reset();
          return false;
        }
        c.rt.emplace(std::move(*rt));
        c.ctx.runtime = &*c.rt;
      }
      return false;
    }
    print_warnings(repo);
    s = std::move(*r);
    return true;
  };
  for (;;) {
    if (pending) {
      // Until the turn can be shown, Ctrl-C cancels it as it does outside the loop: the LLM call
      // ends as "interrupted", nothing is recorded, and the loop goes on from the turn before.
      std::signal(SIGINT, on_sigint);
      auto preview = pending->wait_shown();
      std::signal(SIGINT, SIG_DFL);
      // Consumed by the turn, or pressed once its rollouts were done: then it has already stopped
      // the earlier tasks running behind the shown turn (ctx.cancel is this flag), and the turn
      // ends as interrupted, recording nothing.
      engine::llm_interrupt_flag().store(false);
      if (preview) {
        out(turn_text(repo, *preview, true));
        std::fflush(stdout);
      } else {
        if (!settle() && !s) return failed_rc;  // the first turn failed: there is no session
        if (s) out(turn_text(repo, *s));
      }
    } else {
      out(turn_text(repo, *s));
    }
    std::fflush(stdout);
    LineChoice lc;
    do lc = read_choice(pending.get());
    while (lc.choice == Choice::none);
    if (!settle()) {
      if (!s) return failed_rc;
      continue;
    }
    if (lc.choice == Choice::quit) {
      note("session " + s->id + " stays open; continue with 'skl correct', 'skl accept' …");
      return 0;
    }
    if (lc.choice == Choice::unknown || lc.choice == Choice::help) {
      if (lc.choice == Choice::help) std::fputs(choices_help(), stderr);
      else warn("unknown choice; the keys are a c r h b p R x q");
      continue;
    }
    std::string arg = read_arg(lc);
    TurnFn next;
    switch (lc.choice) {
      case Choice::accept: {
        auto a = engine::accept(repo, c.ctx, false);
        if (!a) {
          report(a.error());
          continue;
        }
        if (!a->failing.empty()) {
          warn("accept refused: " + std::to_string(a->failing.size()) + " earlier task(s) fail with this version");
          for (const auto& f : a->failing) note("  " + f.result + "  " + f.task + "  " + f.reason);
          continue;
        }
        if (a->merged) note("merged with the change the branch made to " + a->skill + " since the session started");
        out("[" + short_oid(a->commit.commit, 7) + "] " + a->commit.subject + "\n");
        return 0;
      }
      case Choice::correct: next = [&repo, &c, arg] { return engine::correct(repo, c.ctx, arg); }; break;
      case Choice::retry: next = [&repo, &c] { return engine::retry(repo, c.ctx); }; break;
      case Choice::hint: next = [&repo, &c, arg] { return engine::hint(repo, c.ctx, arg); }; break;
      case Choice::rerun: next = [&repo, &c] { return engine::rerun(repo, c.ctx); }; break;
      case Choice::back: next = [&repo, &c, n = std::atoi(arg.c_str())] { return engine::back(repo, c.ctx, n); }; break;
      case Choice::pick: next = [&repo, &c, n = std::atoi(arg.c_str())] { return engine::pick(repo, c.ctx, n); }; break;
      case Choice::abandon: {
        auto a = engine::abandon(repo, arg);
        if (!a) report(a.error());
        else out("[" + short_oid(a->commit, 7) + "] " + a->subject + "\n");
        return a ? 0 : 1;
      }
      default: break;
    }
    if (next) pending = std::make_unique<BackgroundTurn>(c.ctx, std::move(next));
  }
}

int run_accept(const TeachOptions& o) {
  auto repo = open_repo();
  if (!repo) return report(repo.error());
  auto c = make_context(*repo, o, false);
  if (!c) return report(c.error());
  auto a = engine::accept(*repo, (*c)->ctx, o.force);
  if (!a) return report(a.error());
  print_warnings(*repo);
  auto failing_json = [&] {
    format::Json f = format::Json::array();
    for (const auto& x : a->failing) f.push_back({{"task", x.task}, {"skill", x.skill}, {"instruction", x.instruction}, {"result", x.result}, {"reason", x.reason}});
    return f;
  };
  if (!a->failing.empty() && !a->forced) {
    if (o.json) out_json(format::Json{{"accepted", false}, {"failing", failing_json()}});
    std::string list;
    for (const auto& f : a->failing) list += "\n  " + f.result + "  " + f.skill + "  " + f.task + "  " + f.instruction + "\n        " + f.reason;
    report(Error::failed("accept refused: " + std::to_string(a->failing.size()) + " earlier task" + (a->failing.size() == 1 ? " fails" : "s fail") +
                             " with this version:" + list,
                         "correct the skill ('skl correct TEXT') or accept anyway with 'skl accept --force' (recorded)"));
    return 1;
  }
  if (a->merged) note("merged with the change the branch made to " + a->skill + " since the session started");
  if (o.json) {
    out_json(format::Json{{"accepted", true}, {"commit", a->commit.commit}, {"subject", a->commit.subject},
                          {"task", a->task_id}, {"forced", a->forced}, {"failing", failing_json()},
                          {"merged", a->merged}});
    return 0;
  }
  out("[" + short_oid(a->commit.commit, 7) + "] " + a->commit.subject + "\n");
  out("task " + a->task_id + " recorded" + (a->forced ? " (forced past " + std::to_string(a->failing.size()) + " failing tasks)" : "") + "\n");
  return 0;
}

int run_abandon(const TeachOptions& o) {
  auto repo = open_repo();
  if (!repo) return report(repo.error());
  auto a = engine::abandon(*repo, o.text);
  if (!a) return report(a.error());
  if (o.json) out_json(format::Json{{"commit", a->commit}, {"subject", a->subject}});
  else out("[" + short_oid(a->commit, 7) + "] " + a->subject + "\n");
  note("the session's ref is kept for inspection");
  return 0;
}

}  // namespace

int run_session_edit(const std::string& file, const std::string& task_file, const std::string& message, bool json) {
  auto repo = open_repo();
  if (!repo) return report(repo.error());
  auto s = engine::load_session(*repo);
  if (!s) return report(Error::invalid("skl edit needs a skill name (no teaching session is open)", "give one: 'skl edit NAME'"));
  if (s->turns.empty()) return report(Error::invalid("the session has no turn to edit"));
  const engine::Candidate& cur = s->turns.back().current();
  std::string source = cur.skill_source, task = cur.task_code;
  if (!file.empty()) {
    auto t = read_input_file(file);
    if (!t) return report(t.error());
    source = *t;
  } else {
    auto t = edit_in_editor(cur.skill_source, ".py", repo->git_dir() + "skl/");
    if (!t) return report(t.error());
    source = t->text;
  }
  if (!task_file.empty()) {
    auto t = read_input_file(task_file);
    if (!t) return report(t.error());
    task = *t;
  }
  TeachOptions o;
  o.json = json;
  auto c = make_context(*repo, o, false);
  if (!c) return report(c.error());
  auto next = engine::edit_turn(*repo, (*c)->ctx, source, task, message);
  if (!next) return report(next.error());
  return show_session(*repo, *next, json);
}

std::string session_status_text(engine::Repo& repo) {
  // The other open sessions, so a session a later `skl teach` replaced is not forgotten.
  std::string others;
  if (auto all = engine::list_sessions(repo)) {
    int n = 0;
    for (const auto& x : *all)
      if (x.status == "open" && !x.current) others += std::string(n++ ? ", " : "") + x.id;
    if (n) others = (n == 1 ? "another open session: " : std::to_string(n) + " other open sessions: ") + others +
                    " ('skl session switch ID')\n";
  }
  auto s = engine::load_session(repo);
  if (!s || s->turns.empty()) return others;
  std::string x = "teaching session " + s->id + " (" + s->status + "): " + s->skill + ", \"" + s->instruction + "\"\n";
  for (const auto& t : s->turns) {
    const auto& c = t.current();
    int pass = 0;
    for (const auto& p : t.prior) pass += p.result == "PASS";
    x += "  turn " + std::to_string(t.number) + "  " + t.event + (t.continues && t.continues != t.number - 1 ? " (from turn " + std::to_string(t.continues) + ")" : "") +
         "  " + (c.rollout.ok ? "ran" : "raised") + (t.prior.empty() ? "" : ", prior " + std::to_string(pass) + "/" + std::to_string(t.prior.size())) +
         (t.candidates.size() > 1 ? ", " + std::to_string(t.candidates.size()) + " candidates" : "") + (t.text.empty() ? "" : "  " + t.text.substr(0, 60)) + "\n";
  }
  return x + others;
}

void setup_teach(CLI::App& app) {
  auto o = std::make_shared<TeachOptions>();
  auto* cmd = add_command(app, "teach", "Teach a skill on a task: the LLM writes it, the simulator shows it, you correct it", o, run_teach);
  cmd->add_option("SKILL", o->skill, "The skill to teach (propose it first)")->required();
  cmd->add_option("--task", o->task, "The task, in words")->required()->type_name("TEXT")->check(utf8_text());
  cmd->add_option("--scene", o->scene, "A scene file, a saved scene's name, a spec such as \"2 red blocks, 1 blue block\", or words for the task-setup prompt")
      ->required()
      ->type_name("SCENE");
  cmd->add_option("--candidates", o->candidates, "Generate N candidates and roll each out (default: 1)")->type_name("N")->check(CLI::Range(1, 8));
  cmd->add_option("--seed", o->seed, "Seed of the rollout and of a spec scene's layout (default: 0)")->type_name("N");
  cmd->add_option("--bug-fix", o->bug_fix, "Automatic bug-fix requests after an exception (default: 1; 0: none)")->type_name("N")->check(CLI::Range(0, 3));
  cmd->add_flag("--no-input", o->no_input, "Run the first turn, print it and leave the session open (the default without a terminal)");
  cmd->add_flag("--json", o->json, "Print the session as JSON");

  auto add_turn = [&](const char* name, const char* desc, auto fn, bool text, bool need_llm,
                      std::shared_ptr<TeachOptions> to = std::make_shared<TeachOptions>()) {
    auto* c = add_command(app, name, desc, to, [fn, need_llm](const TeachOptions& x) { return turn_command(x, need_llm, [&](engine::Repo& r, engine::TeachContext& ctx) { return fn(r, ctx, x); }); });
    if (text) c->add_option("TEXT", to->text, "Your words")->required()->check(utf8_text());
    if (need_llm) c->add_option("--candidates", to->candidates, "Generate N candidates (default: 1)")->type_name("N")->check(CLI::Range(1, 8));
    c->add_flag("--json", to->json, "Print the session as JSON");
    return c;
  };
  add_turn("correct", "Tell the LLM what to change in the current attempt (a new turn)",
           [](engine::Repo& r, engine::TeachContext& c, const TeachOptions& x) { return engine::correct(r, c, x.text); }, true, true);
  add_turn("retry", "Regenerate the current attempt (with --candidates N, several)",
           [](engine::Repo& r, engine::TeachContext& c, const TeachOptions&) { return engine::retry(r, c); }, false, true);
  add_turn("hint", "Give the LLM a hint (\"use place_at\", \"like the task where we stacked\")",
           [](engine::Repo& r, engine::TeachContext& c, const TeachOptions& x) { return engine::hint(r, c, x.text); }, true, true);
  add_turn("rerun", "Roll the current attempt out again",
           [](engine::Repo& r, engine::TeachContext& c, const TeachOptions&) { return engine::rerun(r, c); }, false, false);
  auto bo = std::make_shared<TeachOptions>();
  add_turn("back", "Continue from an earlier turn (the next prompt is built from it)",
           [](engine::Repo& r, engine::TeachContext& c, const TeachOptions& x) { return engine::back(r, c, x.turn); }, false, false, bo)
      ->add_option("TURN", bo->turn, "The turn to continue from ('skl status' lists them)")
      ->required();
  auto po = std::make_shared<TeachOptions>();
  add_turn("pick", "Continue with candidate K of the current turn",
           [](engine::Repo& r, engine::TeachContext& c, const TeachOptions& x) { return engine::pick(r, c, x.turn); }, false, false, po)
      ->add_option("K", po->turn, "The candidate (1 = the first)")
      ->required();
  auto ao = std::make_shared<TeachOptions>();
  auto* acc = add_command(app, "accept", "Accept the current attempt: re-run the earlier tasks, record the task, merge the session", ao, run_accept);
  acc->add_flag("--force", ao->force, "Accept even when earlier tasks fail (recorded in the commit)");
  acc->add_flag("--json", ao->json, "Print the result as JSON");
  auto xo = std::make_shared<TeachOptions>();
  auto* ab = add_command(app, "abandon", "Close the session without changing the branch (its ref is kept)", xo, run_abandon);
  ab->add_option("TEXT", xo->text, "Why (the commit body)")->check(utf8_text());
  ab->add_flag("--json", xo->json, "Print the commit as JSON");
}

}  // namespace skl::cli
