// Skill-level operations (SPEC §3): propose, edit, mv, rm, revert, show — each mutation one
// commit with a human subject, the user's text as the body and Skl-* trailers.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "engine/llm.h"
#include "engine/repo.h"
#include "repo_format/json_io.h"

namespace skl::engine {

// "move_block@3", "move_block@main", "move_block@a1b2c3d", "move_block".
struct SkillRef {
  std::string name;
  std::string rev;  // empty = the current branch tip
};
Result<SkillRef> parse_skill_ref(std::string_view text);

struct SkillVersion {
  std::string id, name, status, description, created;
  std::string source;
  std::string commit;         // commit the skill was read from
  int version = 0;            // version number at that commit (0 = before its first version)
  int version_count = 0;      // versions on the current branch
  std::string version_commit; // commit that made that version
  std::string event;          // event of version_commit
  int64_t time = 0;           // of version_commit
  std::vector<std::string> calls;    // skills it calls (at that commit)
  std::vector<std::string> callers;  // skills that call it (current branch tip)
};
Result<SkillVersion> resolve_skill(Repo& repo, const SkillRef& ref);

struct CommitResult {
  std::string commit;
  std::string subject;
};

struct SkillSummary {
  std::string id, name, status, description;
  int versions = 0;
  std::vector<std::string> calls;
};
// The skills on the current branch, by name.
Result<std::vector<SkillSummary>> list_skills(Repo& repo);

struct SkillSource {
  std::string name, source;
};
// Every skill's source at a revision (a commit, a branch; empty = the current branch tip), by
// name: what a rollout's code may call.
Result<std::vector<SkillSource>> skill_sources(Repo& repo, const std::string& rev = "");

// ---- LLM-made revisions (SPEC §4, §7) ----------------------------------------------------------

// One request to the LLM and its answer.
struct LlmExchange {
  std::vector<ChatMessage> messages;  // as sent: a re-ask carries the first answer and the re-ask
  std::string answer;
  CallRecord call;
};

// One prompt family rendered and answered, with its one automatic re-ask when one was needed.
struct LlmStep {
  std::string family, family_sha256, rendered_sha256;
  std::vector<LlmExchange> exchanges;  // one, or two after a re-ask
  std::string reask_problems;          // what was wrong with the re-asked answer (empty: none)
};

// What an LLM-made commit records: the trailers Skl-Model and, per step in order, Skl-Prompt (the
// rendered prompt's SHA-256); and the whole transcript as transcripts/<event>-<skill>-<16 hex>.json
// (canonical JSON, repo_format/FORMAT.md) in the same commit.
struct LlmProvenance {
  std::string model;
  std::vector<LlmStep> steps;
  bool edited = false;  // the person changed the answer by hand before it was committed
};

// The transcript file's JSON (what propose_skill and refine_header commit).
format::Json transcript_json(const std::string& event, const std::string& skill, const LlmProvenance& llm);

// A new skill from a header and docstring, written by hand or, with `llm`, by the LLM (the
// transcript is committed with it; its path goes to `transcript_path` when given). `message` is the
// user's text.
Result<CommitResult> propose_skill(Repo& repo, const std::string& name, const std::string& header,
                                   const std::string& message, const LlmProvenance* llm = nullptr,
                                   std::string* transcript_path = nullptr);

// A new header (def line(s) and docstring) for an existing skill, made by the LLM from the user's
// words (event refine-header). A proposed skill's source becomes the header; an implemented one
// keeps its body (and anything above the def line). Refused when the header names another function
// (renaming is `skl mv`), when nothing changes, and, like edit_skill, when the skill is no longer
// `expected_source`. `message` is the user's words.
Result<CommitResult> refine_header(Repo& repo, const std::string& name, const std::string& header,
                                   const std::string& message, const std::optional<std::string>& expected_source,
                                   const LlmProvenance* llm = nullptr, std::string* transcript_path = nullptr);

// The def line(s) and docstring of the top-level `def name(` in `source`, ending in a newline.
Result<std::string> skill_header(const std::string& source, const std::string& name);
// `source` with its def line(s) and docstring replaced by `header`; the body and the lines above
// the def are kept, and the header's docstring takes the body's indentation.
Result<std::string> replace_header(const std::string& source, const std::string& name, const std::string& header);

// A new revision by hand. `expected_source` is the source the edit started from (read before the
// user edited): when the skill changed since, the edit is refused with a retry hint and nothing
// is written. During a merge with this skill in conflict, the edit records the resolution.
Result<CommitResult> edit_skill(Repo& repo, const std::string& name, const std::string& source,
                                const std::string& message, const std::optional<std::string>& expected_source);

Result<CommitResult> move_skill(Repo& repo, const std::string& old_name, const std::string& new_name,
                                const std::string& message);
Result<CommitResult> remove_skill(Repo& repo, const std::string& name, const std::string& message);
// Restores the source of SKILL@REV (default: the version before the current one) as a new commit.
Result<CommitResult> revert_skill(Repo& repo, const SkillRef& ref, const std::string& message);

// Checks a skill source without running Python: a top-level `def NAME(` and, when
// `need_docstring`, a docstring right after the signature. Returns the docstring's first line.
Result<std::string> check_skill_source(const std::string& name, const std::string& source, bool need_docstring);
// The source with its top-level `def OLD(` renamed to `def NEW(`.
std::string rename_def(const std::string& source, const std::string& old_name, const std::string& new_name);

}  // namespace skl::engine
