#include "repo_format/tree_path.h"

#include <cstdint>
#include <cstdio>

namespace skl::format {
namespace {

// One UTF-8 sequence at the start of `s`: its code point and length, or length 0 when it is not
// valid UTF-8 (a stray continuation byte, a truncated sequence, an overlong form, a surrogate, or
// beyond U+10FFFF).
struct Decoded {
  char32_t cp = 0;
  size_t len = 0;
};

Decoded decode(std::string_view s) {
  auto b = [&](size_t i) { return static_cast<unsigned char>(s[i]); };
  unsigned char c = b(0);
  if (c < 0x80) return {c, 1};
  size_t len;
  char32_t cp;
  char32_t min;
  if ((c & 0xe0) == 0xc0) {
    len = 2, cp = c & 0x1f, min = 0x80;
  } else if ((c & 0xf0) == 0xe0) {
    len = 3, cp = c & 0x0f, min = 0x800;
  } else if ((c & 0xf8) == 0xf0) {
    len = 4, cp = c & 0x07, min = 0x10000;
  } else {
    return {};
  }
  if (s.size() < len) return {};
  for (size_t i = 1; i < len; ++i) {
    if ((b(i) & 0xc0) != 0x80) return {};
    cp = (cp << 6) | (b(i) & 0x3f);
  }
  if (cp < min || cp > 0x10ffff || (cp >= 0xd800 && cp <= 0xdfff)) return {};
  return {cp, len};
}

// Code points HFS+ leaves out when it compares names, so `.g\u200cit` is `.git` on a Mac.
bool hfs_ignorable(char32_t cp) {
  return (cp >= 0x200c && cp <= 0x200f) || (cp >= 0x202a && cp <= 0x202e) || (cp >= 0x206a && cp <= 0x206f) ||
         cp == 0xfeff;
}

char lower(char c) { return c >= 'A' && c <= 'Z' ? static_cast<char>(c - 'A' + 'a') : c; }

// Does `name` (valid UTF-8) name git's directory on some file system a clone may land on?
// NTFS drops trailing dots and spaces and reads `name:stream` as `name`; both NTFS and HFS+
// compare case-insensitively; HFS+ ignores the code points above; `git~1` is the 8.3 short name
// NTFS gives `.git`.
bool names_dot_git(std::string_view name) {
  std::string folded;  // lowercase ASCII, HFS+-ignorable code points dropped
  for (size_t i = 0; i < name.size();) {
    Decoded d = decode(name.substr(i));
    if (d.len == 0) return false;  // reported as invalid UTF-8
    if (!hfs_ignorable(d.cp)) folded.append(name.substr(i, d.len));
    i += d.len;
  }
  for (char& c : folded) c = lower(c);
  std::string_view rest;
  if (folded.rfind(".git", 0) == 0) rest = std::string_view(folded).substr(4);
  else if (folded.rfind("git~1", 0) == 0) rest = std::string_view(folded).substr(5);
  else return false;
  for (char c : rest) {
    if (c == ':') return true;  // an NTFS alternate data stream of `.git`
    if (c != '.' && c != ' ') return false;
  }
  return true;
}

std::string hex_byte(unsigned char c) {
  char buf[8];
  std::snprintf(buf, sizeof buf, "\\x%02x", c);
  return buf;
}

}  // namespace

std::optional<std::string> path_component_problem(std::string_view name) {
  if (name.empty()) return "an empty name";
  if (name == ".") return "'.' is the directory itself";
  if (name == "..") return "'..' leads out of the directory";
  if (name.size() > k_max_name_bytes) return "a name longer than " + std::to_string(k_max_name_bytes) + " bytes";
  for (size_t i = 0; i < name.size();) {
    unsigned char c = static_cast<unsigned char>(name[i]);
    if (c == '/') return "a name with '/' in it";
    if (c == '\\') return "a name with '\\' in it (a directory separator on Windows)";
    if (c < 0x20 || c == 0x7f) return "a name with the control character " + hex_byte(c) + " in it";
    Decoded d = decode(name.substr(i));
    if (d.len == 0) return "a name that is not valid UTF-8";
    if (d.cp >= 0x80 && d.cp <= 0x9f) {
      char buf[16];
      std::snprintf(buf, sizeof buf, "U+%04X", static_cast<unsigned>(d.cp));
      return "a name with the control character " + std::string(buf) + " in it";
    }
    i += d.len;
  }
  if (name == ".git") return "'.git' is git's own directory";
  if (names_dot_git(name)) return "'" + display_path(name) + "' is another spelling of '.git', git's own directory";
  return std::nullopt;
}

std::optional<std::string> tree_entry_problem(std::string_view name, unsigned mode) {
  if (auto p = path_component_problem(name)) return p;
  switch (mode) {
    case k_mode_tree:
    case k_mode_blob:
    case k_mode_blob_executable:
    case k_mode_blob_group_writable: return std::nullopt;
    case k_mode_symlink: return "a symbolic link (mode 120000); skl writes only plain files and directories";
    case k_mode_gitlink: return "a submodule (mode 160000); skl writes only plain files and directories";
    default: {
      char buf[16];
      std::snprintf(buf, sizeof buf, "%06o", mode);
      return "an entry of unknown mode " + std::string(buf);
    }
  }
}

std::string display_path(std::string_view path) {
  std::string out;
  out.reserve(path.size());
  for (size_t i = 0; i < path.size();) {
    unsigned char c = static_cast<unsigned char>(path[i]);
    if (c == '\\') {
      out += "\\\\";
      ++i;
      continue;
    }
    if (c < 0x20 || c == 0x7f) {
      out += hex_byte(c);
      ++i;
      continue;
    }
    Decoded d = decode(path.substr(i));
    if (d.len == 0 || (d.cp >= 0x80 && d.cp <= 0x9f)) {
      // Invalid UTF-8 and C1 controls (U+009B is a terminal's CSI): byte by byte.
      size_t n = d.len == 0 ? 1 : d.len;
      for (size_t k = 0; k < n; ++k) out += hex_byte(static_cast<unsigned char>(path[i + k]));
      i += n;
      continue;
    }
    out.append(path.substr(i, d.len));
    i += d.len;
  }
  return out;
}

}  // namespace skl::format
