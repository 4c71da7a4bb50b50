#include "cli/common.h"

#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>

namespace skl::cli {
namespace fs = std::filesystem;

Globals& globals() {
  static Globals g;
  return g;
}

static int g_exit = 0;
void set_exit(int code) { g_exit = code; }
int exit_code() { return g_exit; }

const CLI::Validator& utf8_text() {
  // No description: --help shows the option as before.
  static const CLI::Validator v([](std::string& s) { return format::utf8_problem(s, "the text"); }, "");
  return v;
}

engine::OpContext op_context() {
  engine::OpContext ctx;
  ctx.command_line = globals().command_line;
  const char* name = std::getenv("GIT_AUTHOR_NAME");
  const char* email = std::getenv("GIT_AUTHOR_EMAIL");
  if (name && *name && email && *email) ctx.identity = engine::Identity{name, email};
  if (const char* t = std::getenv("SKL_LOCK_TIMEOUT_MS")) ctx.lock_timeout_ms = std::atoi(t);
  return ctx;
}

Result<engine::Repo> open_repo() { return engine::Repo::open(globals().dir, op_context()); }

namespace {

void write_all(std::FILE* f, std::string_view text) {
  if (std::fwrite(text.data(), 1, text.size(), f) != text.size()) {
    if (errno == EPIPE) std::_Exit(0);
  }
}

}  // namespace

int report(const Error& e) {
  std::string text = colored("error:", "\033[31m", globals().color_err) + " " + e.message + "\n";
  if (!e.hint.empty()) text += colored("hint:", "\033[33m", globals().color_err) + " " + e.hint + "\n";
  write_all(stderr, for_terminal(text));
  return exit_code_for(e.kind);
}

void warn(const std::string& message, const std::string& hint) {
  std::string text = colored("warning:", "\033[33m", globals().color_err) + " " + message + "\n";
  if (!hint.empty()) text += colored("hint:", "\033[33m", globals().color_err) + " " + hint + "\n";
  write_all(stderr, for_terminal(text));
}

void print_warnings(engine::Repo& repo) {
  for (const auto& w : repo.take_warnings()) warn(w.message, w.hint);
}

void note(const std::string& message) { write_all(stderr, for_terminal(message + "\n")); }

void note_part(const std::string& text) {
  write_all(stderr, text);
  std::fflush(stderr);
}

Result<std::string> read_input_file(const std::string& path) {
  if (path == "-") {
    std::ostringstream ss;
    ss << std::cin.rdbuf();
    return ss.str();
  }
  std::error_code ec;
  if (fs::is_directory(path, ec)) return Error::invalid("'" + path + "' is a directory, not a file");
  std::ifstream in(path, std::ios::binary);
  if (!in) return Error::invalid("cannot read '" + path + "': " + std::strerror(errno));
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

Result<EditedText> edit_in_editor(const std::string& initial, const std::string& suffix, const std::string& keep_dir) {
  const char* editor = std::getenv("VISUAL");
  if (!editor || !*editor) editor = std::getenv("EDITOR");
  if (!editor || !*editor) editor = "vi";
  std::error_code ec;
  fs::create_directories(keep_dir, ec);
  // A file of its own per session: the text of an edit that was refused (retry) or whose editor
  // failed is kept there, and a second `skl edit` of the same skill must not overwrite it.
  std::string templ = keep_dir + "EDIT-XXXXXX" + suffix;
  int fd = ::mkstemps(templ.data(), static_cast<int>(suffix.size()));
  if (fd < 0) return Error::environment("cannot create a file in '" + keep_dir + "': " + std::strerror(errno));
  ::close(fd);
  EditedText edited;
  edited.path = templ;
  {
    std::ofstream f(edited.path, std::ios::trunc | std::ios::binary);
    f << initial;
    if (!f) return Error::environment("cannot write '" + edited.path + "'");
  }
  std::string cmd = std::string(editor) + " '" + edited.path + "'";
  int rc = std::system(cmd.c_str());
  if (rc == -1 || !WIFEXITED(rc) || WEXITSTATUS(rc) != 0)
    return Error::failed("the editor '" + std::string(editor) + "' failed; nothing was changed",
                         "your text is kept in " + edited.path);
  SKL_TRY(edited.text, read_input_file(edited.path));
  return edited;
}

std::string short_oid(const std::string& oid, size_t n) { return oid.substr(0, n); }

std::string format_time(int64_t t, int tz) {
  std::time_t local = static_cast<std::time_t>(t + tz * 60);
  std::tm tm{};
  gmtime_r(&local, &tm);
  char buf[40];
  std::strftime(buf, sizeof buf, "%Y-%m-%d %H:%M:%S", &tm);
  char zone[24];
  std::snprintf(zone, sizeof zone, "%c%02d%02d", tz < 0 ? '-' : '+', std::abs(tz) / 60, std::abs(tz) % 60);
  return std::string(buf) + " " + zone;
}

std::string relative_time(int64_t t) {
  int64_t d = static_cast<int64_t>(std::time(nullptr)) - t;
  auto unit = [](int64_t n, const char* u) { return std::to_string(n) + " " + u + (n == 1 ? "" : "s") + " ago"; };
  if (d < 60) return unit(d < 0 ? 0 : d, "second");
  if (d < 3600) return unit(d / 60, "minute");
  if (d < 86400) return unit(d / 3600, "hour");
  if (d < 86400 * 60) return unit(d / 86400, "day");
  if (d < 86400 * 730) return unit(d / (86400 * 30), "month");
  return unit(d / (86400 * 365), "year");
}

void out(const std::string& text) { write_all(stdout, for_terminal(text)); }

void out_json(const format::Json& j) { write_all(stdout, json_text(j)); }

void out_data(const std::string& bytes) { write_all(stdout, bytes); }

}  // namespace skl::cli
