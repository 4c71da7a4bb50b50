// Shared by the cli/cmd_*.cpp files: global options, opening the repository, printing results,
// errors, warnings and hints in git's style (SPEC §3), and exit codes.
#pragma once

#include <CLI/CLI.hpp>

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "engine/repo.h"
#include "cli/terminal.h"
#include "repo_format/json_io.h"
#include "repo_format/result.h"

namespace skl::cli {

struct Globals {
  std::string dir = ".";     // -C DIR
  std::string command_line;  // for the operation log
  bool color_out = false;    // colour on stdout (a TTY and no NO_COLOR)
  bool color_err = false;
};
Globals& globals();

// Set by a subcommand's callback; main() returns it.
void set_exit(int code);
int exit_code();

// Registers a subcommand whose callback runs `run` and records its exit code. Every cmd file
// uses it so that errors, warnings and exit codes are handled in one place.
template <typename Options, typename Run>
CLI::App* add_command(CLI::App& app, const char* name, const char* description, std::shared_ptr<Options> opts, Run run) {
  CLI::App* cmd = app.add_subcommand(name, description);
  cmd->callback([opts, run] { set_exit(run(*opts)); });
  return cmd;
}

// The check of every option whose words go into records, prompts or commit messages (a task, an
// instruction, a correction, -m): JSON cannot carry bytes that are not UTF-8, so they are a usage
// error (exit 2) that names the option. File names are not checked: a path may be any bytes.
const CLI::Validator& utf8_text();

engine::OpContext op_context();
Result<engine::Repo> open_repo();

// Everything skl prints for people goes through out(), note(), warn() and report(), which show
// control characters instead of sending them to the terminal (cli/terminal.h): repository
// content (commit messages, docstrings, instructions, names) and code output may hold any bytes.

// Prints "error: …" and "hint: …" on stderr and returns the exit code for the error's kind.
int report(const Error& e);
void print_warnings(engine::Repo& repo);
void warn(const std::string& message, const std::string& hint = {});
// Progress and status lines go to stderr (stdout carries results only).
void note(const std::string& message);
// `text` on stderr as it is, without a newline: a prompt, or a progress line that redraws itself.
void note_part(const std::string& text);

// Reads a whole file ("-" = stdin); a clear error when it cannot.
Result<std::string> read_input_file(const std::string& path);
// Opens $VISUAL / $EDITOR (default vi) on `initial` in a new file under `keep_dir`; returns the
// edited text and the file, which the caller removes once the text is safely committed.
struct EditedText {
  std::string text;
  std::string path;
};
Result<EditedText> edit_in_editor(const std::string& initial, const std::string& suffix, const std::string& keep_dir);

// Output helpers.
std::string short_oid(const std::string& oid, size_t n = 10);
std::string format_time(int64_t t, int tz_offset_min);  // "2026-12-13 02:30:00 +0000"
std::string relative_time(int64_t t);                  // "3 minutes ago"

// Writes human-readable `text` to stdout through visible() (colour codes from colored() kept); a
// closed pipe (skl log | head) ends quietly.
void out(const std::string& text);
// Writes `j` to stdout exactly, as json_text() (cli/terminal.h) makes it: every --json.
void out_json(const format::Json& j);
// Writes `bytes` to stdout unchanged: data that is not for people (a skill's source for a file).
void out_data(const std::string& bytes);

}  // namespace skl::cli
