#include "cli/transfer.h"

#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>

#include "cli/common.h"

namespace skl::cli {
namespace fs = std::filesystem;

namespace {

std::string human_bytes(size_t n) {
  char buf[32];
  if (n < 1024) std::snprintf(buf, sizeof buf, "%zu bytes", n);
  else if (n < 1024 * 1024) std::snprintf(buf, sizeof buf, "%.2f KiB", n / 1024.0);
  else std::snprintf(buf, sizeof buf, "%.2f MiB", n / (1024.0 * 1024.0));
  return buf;
}

}  // namespace

TransferReporter::TransferReporter(bool quiet, bool server_lines_always)
    : m_tty(isatty(STDERR_FILENO) != 0), m_quiet(quiet), m_server_lines_always(server_lines_always) {}

TransferReporter::~TransferReporter() { finish(); }

engine::RemoteOptions TransferReporter::options() {
  engine::RemoteOptions o;
  o.callbacks.on_transfer = [this](const engine::TransferProgress& p) { on_transfer(p); };
  o.callbacks.on_push_transfer = [this](const engine::PushProgress& p) { on_push(p); };
  o.callbacks.on_server_message = [this](std::string_view t) { on_message(t); };
  if (const char* home = std::getenv("HOME"); home && *home) {
    std::string ssh = std::string(home) + "/.ssh/";
    // ed25519 and ECDSA only: libssh2 1.10 signs RSA with SHA-1, which servers refuse.
    o.ssh.key_files = {ssh + "id_ed25519", ssh + "id_ecdsa"};
    o.ssh.known_hosts = ssh + "known_hosts";
  }
  if (const char* user = std::getenv("USER"); user && *user) o.ssh.default_user = user;
  const char* agent = std::getenv("SSH_AUTH_SOCK");
  o.ssh.use_agent = agent && *agent;
  return o;
}

void TransferReporter::end_line() {
  if (m_line_open) std::fputc('\n', stderr);
  m_line_open = false;
  m_last_percent = -1;
}

void TransferReporter::on_transfer(const engine::TransferProgress& p) {
  if (!m_tty || m_quiet || p.total_objects == 0 || m_done) return;
  int percent = static_cast<int>(100 * p.received_objects / p.total_objects);
  if (percent == m_last_percent) return;
  m_last_percent = percent;
  std::fprintf(stderr, "\rReceiving objects: %3d%% (%zu/%zu), %s%s", percent, p.received_objects, p.total_objects,
               human_bytes(p.received_bytes).c_str(), p.received_objects == p.total_objects ? ", done." : "");
  m_line_open = true;
  if (p.received_objects == p.total_objects) {
    m_done = true;  // indexing reports 100% again: draw the finished line once
    end_line();
  }
}

void TransferReporter::on_push(const engine::PushProgress& p) {
  if (!m_tty || m_quiet || p.total == 0 || m_done) return;
  int percent = static_cast<int>(100 * p.current / p.total);
  if (percent == m_last_percent) return;
  m_last_percent = percent;
  std::fprintf(stderr, "\rWriting objects: %3d%% (%zu/%zu), %s%s", percent, p.current, p.total,
               human_bytes(p.bytes).c_str(), p.current == p.total ? ", done." : "");
  m_line_open = true;
  if (p.current == p.total) {
    m_done = true;
    end_line();
  }
}

void TransferReporter::on_message(std::string_view text) {
  if (!m_server_lines_always && (!m_tty || m_quiet)) return;
  m_pending.append(text);
  // Split into segments ending in '\n' (a line) or '\r' (a progress redraw).
  size_t start = 0;
  for (size_t i = 0; i < m_pending.size(); ++i) {
    char c = m_pending[i];
    if (c != '\n' && c != '\r') continue;
    std::string seg = m_pending.substr(start, i - start);
    start = i + 1;
    if (c == '\r') {
      if (m_tty && !m_quiet) {
        std::fprintf(stderr, "\rremote: %s", visible_line(seg).c_str());  // the server's text, shown
        m_line_open = true;
      }
      continue;
    }
    if (m_line_open) std::fputc(m_tty ? '\r' : '\n', stderr);
    m_line_open = false;
    std::fprintf(stderr, "remote: %s\n", visible_line(seg).c_str());
  }
  m_pending.erase(0, start);
}

void TransferReporter::finish() {
  if (!m_pending.empty()) {
    end_line();
    std::fprintf(stderr, "remote: %s\n", visible_line(m_pending).c_str());
    m_pending.clear();
  }
  end_line();
  std::fflush(stderr);
}

std::string normalize_url(const std::string& url) {
  if (url.empty() || url.find("://") != std::string::npos) return url;
  auto colon = url.find(':');
  auto slash = url.find('/');
  if (colon != std::string::npos && (slash == std::string::npos || colon < slash)) return url;  // host:path
  fs::path p(url);
  if (p.is_relative()) p = fs::path(globals().dir) / p;
  std::error_code ec;
  fs::path abs = fs::absolute(p, ec);
  if (ec) return url;
  std::string s = abs.lexically_normal().string();
  while (s.size() > 1 && s.back() == '/') s.pop_back();
  return s;
}

}  // namespace skl::cli
