// Tree entry names and modes (repo_format/tree_path.h): every entry of a pulled tree is checked
// before anything is checked out. Input: 4 bytes of mode (little-endian), then the name's bytes.
// Beyond "no crash": an accepted entry is a plain file or directory whose name has no `/`, `\`,
// NUL or control byte, is not empty, `.` or `..`, is not `.git` in any case or with trailing dots
// and spaces, is UTF-8, and is short enough; display_path never emits a control byte.
#include <cstring>

#include "repo_format/json_io.h"
#include "repo_format/tree_path.h"
#include "tests/fuzz/fuzz_support.h"

using namespace skl;

namespace {

std::string lower(std::string_view s) {
  std::string out(s);
  for (char& c : out)
    if (c >= 'A' && c <= 'Z') c = static_cast<char>(c - 'A' + 'a');
  return out;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, size_t size) {
  if (size < 4) return 0;
  unsigned mode = data[0] | data[1] << 8 | data[2] << 16 | static_cast<unsigned>(data[3]) << 24;
  std::string_view name = fuzz::text_of(data + 4, size - 4);
  auto problem = format::tree_entry_problem(name, mode);
  auto component = format::path_component_problem(name);
  std::string shown = format::display_path(name);
  for (unsigned char c : shown) SKL_FUZZ_REQUIRE(c >= 0x20 && c != 0x7f, shown);
  SKL_FUZZ_REQUIRE(format::invalid_utf8_at(shown) == std::string_view::npos, shown);
  if (problem) return 0;
  const std::string why = "accepted: [" + shown + "] mode " + std::to_string(mode);
  SKL_FUZZ_REQUIRE(!component, why);  // an accepted entry has an accepted name
  SKL_FUZZ_REQUIRE(mode == format::k_mode_tree || mode == format::k_mode_blob || mode == format::k_mode_blob_executable ||
                       mode == format::k_mode_blob_group_writable,
                   why);
  SKL_FUZZ_REQUIRE(!name.empty() && name != "." && name != "..", why);
  SKL_FUZZ_REQUIRE(name.size() <= format::k_max_name_bytes, why);
  SKL_FUZZ_REQUIRE(format::invalid_utf8_at(name) == std::string_view::npos, why);
  for (unsigned char c : name) SKL_FUZZ_REQUIRE(c >= 0x20 && c != 0x7f && c != '/' && c != '\\', why);
  std::string l = lower(name);
  while (!l.empty() && (l.back() == '.' || l.back() == ' ')) l.pop_back();
  SKL_FUZZ_REQUIRE(l != ".git" && l != "git~1", why);
  SKL_FUZZ_REQUIRE(l.rfind(".git:", 0) != 0, why);
  return 0;
}
