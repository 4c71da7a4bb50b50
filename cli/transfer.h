// Shared by cmd_clone, cmd_fetch, cmd_pull and cmd_push: the RemoteOptions the engine needs
// (progress callbacks, ssh keys and known_hosts from $HOME / SSH_AUTH_SOCK) and URL clean-up.
#pragma once

#include <memory>
#include <string>

#include "engine/remote.h"

namespace skl::cli {

// Draws transfer progress on stderr when stderr is a TTY, and passes the server's messages on as
// "remote: …" lines: on a TTY all of them; otherwise, with `server_lines_always` (push: a hook
// that rejects the push explains itself there), its complete lines but no progress redraws.
class TransferReporter {
 public:
  explicit TransferReporter(bool quiet, bool server_lines_always = false);
  ~TransferReporter();
  TransferReporter(const TransferReporter&) = delete;
  TransferReporter& operator=(const TransferReporter&) = delete;

  // Options whose callbacks report to this object; it must outlive the transfer.
  engine::RemoteOptions options();
  // Ends a progress line and prints what is left of a server message.
  void finish();

 private:
  void on_transfer(const engine::TransferProgress& p);
  void on_push(const engine::PushProgress& p);
  void on_message(std::string_view text);
  void end_line();

  bool m_tty = false;
  bool m_quiet = false;
  bool m_server_lines_always = false;
  bool m_line_open = false;  // a progress line without its newline yet
  int m_last_percent = -1;
  bool m_done = false;       // the 100% line is drawn
  std::string m_pending;     // server text not yet ending in a newline
};

// A local path (no scheme, not host:path) made absolute against -C DIR, so a remote URL keeps
// working from any directory; other URLs unchanged.
std::string normalize_url(const std::string& url);

}  // namespace skl::cli
