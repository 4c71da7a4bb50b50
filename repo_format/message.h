// Commit messages of skl events (SPEC §4): a human subject, the user's text as the body, and
// single-line trailers that plain `git interpret-trailers --parse` reads.
#pragma once

#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace skl::format {

// Trailer keys skl writes.
inline constexpr const char* k_trailer_event = "Skl-Event";
inline constexpr const char* k_trailer_skill = "Skl-Skill";        // skill name at that commit
inline constexpr const char* k_trailer_skill_id = "Skl-Skill-Id";  // stable id
inline constexpr const char* k_trailer_task = "Skl-Task";
inline constexpr const char* k_trailer_session = "Skl-Session";
inline constexpr const char* k_trailer_model = "Skl-Model";
inline constexpr const char* k_trailer_prompt = "Skl-Prompt";
inline constexpr const char* k_trailer_result = "Skl-Result";
inline constexpr const char* k_trailer_revert_of = "Skl-Reverts";
inline constexpr const char* k_trailer_renamed_from = "Skl-Renamed-From";

// Event kinds (SPEC §2, plus init, mv and rm, which also change the repository).
bool is_event_kind(std::string_view kind);
const std::vector<std::string_view>& event_kinds();

struct CommitMessage {
  std::string subject;
  std::string body;
  std::vector<std::pair<std::string, std::string>> trailers;

  // First value of a trailer, or empty.
  std::string trailer(std::string_view key) const;
  // All values of a trailer, in order (a merge names several skills).
  std::vector<std::string> trailers_named(std::string_view key) const;
  void add(std::string key, std::string value);  // ignores empty values
};

// Subject on one line; body kept as written (trailing blank lines trimmed; a line git would take
// for a patch divider or scissors gets one extra leading space, which parse_message removes);
// trailers last, one per line, values folded to one line so git and libgit2 parse them the same way.
std::string format_message(const CommitMessage& m);
CommitMessage parse_message(std::string_view raw);

}  // namespace skl::format
