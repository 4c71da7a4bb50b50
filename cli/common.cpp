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

int report(const Error& e) {
  std::string prefix = colored("error:", "\033[31m", globals().color_err);
  std::fprintf(stderr, "%s %s\n", prefix.c_str(), e.message.c_str());
  if (!e.hint.empty()) std::fprintf(stderr, "%s %s\n", colored("hint:", "\033[33m", globals().color_err).c_str(), e.hint.c_str());
  return exit_code_for(e.kind);
}

void warn(const std::string& message, const std::string& hint) {
  std::fprintf(stderr, "%s %s\n", colored("warning:", "\033[33m", globals().color_err).c_str(), message.c_str());
  if (!hint.empty()) std::fprintf(stderr, "%s %s\n", colored("hint:", "\033[33m", globals().color_err).c_str(), hint.c_str());
}

void print_warnings(engine::Repo& repo) {
  for (const auto& w : repo.take_warnings()) warn(w.message, w.hint);
}

void note(const std::string& message) { std::fprintf(stderr, "%s\n", message.c_str()); }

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

std::string colored(const std::string& s, const char* ansi, bool enabled) {
  return enabled ? std::string(ansi) + s + "\033[0m" : s;
}

std::string json_escape(const std::string& s) {
  std::string o;
  for (char c : s) {
    switch (c) {
      case '"': o += "\\\""; break;
      case '\\': o += "\\\\"; break;
      case '\n': o += "\\n"; break;
      case '\t': o += "\\t"; break;
      case '\r': o += "\\r"; break;
      default:
        if (static_cast<unsigned char>(c) < 0x20) {
          char b[8];
          std::snprintf(b, sizeof b, "\\u%04x", c);
          o += b;
        } else {
          o += c;
        }
    }
  }
  return o;
}

void out(const std::string& text) {
  if (std::fwrite(text.data(), 1, text.size(), stdout) != text.size()) {
    if (errno == EPIPE) std::_Exit(0);
  }
}

}  // namespace skl::cli
