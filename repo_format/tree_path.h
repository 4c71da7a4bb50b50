// Which names a tree entry of a skl repository may have (FORMAT.md, "Paths a tree may hold").
// A tree comes from whoever pushed it, and skl writes it into the working tree: a name such as
// `..` or `.git` would write outside the working tree or into git's own directory, a symbolic
// link would redirect later writes. These checks are plain C++ over bytes (no libgit2), so they
// can be fuzzed; engine/tree_check.h applies them to whole trees.
#pragma once

#include <optional>
#include <string>
#include <string_view>

namespace skl::format {

// Git's entry modes (octal), as written in a tree object.
constexpr unsigned k_mode_tree = 0040000;
constexpr unsigned k_mode_blob = 0100644;
constexpr unsigned k_mode_blob_executable = 0100755;
constexpr unsigned k_mode_blob_group_writable = 0100664;  // written by very old git; git reads it as 100644
constexpr unsigned k_mode_symlink = 0120000;
constexpr unsigned k_mode_gitlink = 0160000;

// The longest name a tree entry may have, in bytes (NAME_MAX of Linux file systems).
constexpr size_t k_max_name_bytes = 255;

// Why a single path component cannot be written into a working tree, or nullopt when it can:
// empty, `.`, `..`, `.git` in any case and with trailing dots or spaces or an NTFS stream
// (`.GIT`, `.git.`, `.git `, `.git::$DATA`), also with the code points HFS+ ignores (U+200C …),
// the NTFS short name `git~1`, a `/`, `\`, NUL or another control character (C0, DEL, C1),
// invalid UTF-8, longer than k_max_name_bytes. The reason is lowercase, for "… 'PATH': REASON".
std::optional<std::string> path_component_problem(std::string_view name);

// The same for a tree entry, and its mode: only plain files (100644, 100755) and directories are
// written; symbolic links (120000) and submodules (160000) are refused.
std::optional<std::string> tree_entry_problem(std::string_view name, unsigned mode);

// `path` for a message: printable ASCII and valid UTF-8 as they are, a backslash as `\\`, every
// other byte (control characters, invalid UTF-8) as `\xNN`, so a hostile name cannot move the
// cursor or clear the screen.
std::string display_path(std::string_view path);

}  // namespace skl::format
