// What skl writes for people may hold repository content and code output, which can be any
// bytes. These functions make it safe for a terminal; cli/common.h's out(), note(), warn() and
// report() apply them to everything they print.
#pragma once

#include <string>
#include <string_view>

#include "repo_format/json_io.h"

namespace skl::cli {

// Text made safe for a terminal: \n and \t stay; other C0 controls and DEL in caret notation
// (ESC "^[", BEL "^G", CR "^M", DEL "^?"), C1 controls (U+0080-U+009F) as "\u0080"-"\u009f", and
// bytes that are not UTF-8 as "\xff". Valid UTF-8 without control characters comes back unchanged.
std::string visible(std::string_view s);
// The same for one field that must stay on its line (a name in a list): \n and \t shown too.
std::string visible_line(std::string_view s);

// `s` in the colour `ansi` (an SGR code such as "\033[31m") when `enabled`, marked so that
// for_terminal() passes the code on; the code is dropped unless it is an SGR ("\033[...m").
std::string colored(const std::string& s, const char* ansi, bool enabled);
// visible(text), except the colour codes colored() added in this process, which stay codes.
std::string for_terminal(std::string_view text);

// `j` as --json prints it: sorted keys, 2-space indent, final newline, the exact value. Bytes that
// are not UTF-8 cannot be carried by JSON: they come out as U+FFFD (error_handler_t::replace, as a
// JSON reader would), never as an exception; DEL and C1 controls as \u escapes (the same value,
// and safe on a terminal).
std::string json_text(const format::Json& j);

}  // namespace skl::cli
