#include "repo_format/message.h"

#include <gtest/gtest.h>

#include "tests/support/temp_dir.h"

namespace skl::format {
namespace {

using Trailers = std::vector<std::pair<std::string, std::string>>;

CommitMessage edit_message() {
  CommitMessage m;
  m.subject = "correct move_block_next_to: leave a 5 mm gap";
  m.body = "The block touched the reference.\nLeave a gap of 5 mm.\n\nSecond paragraph.";
  m.add(k_trailer_event, "correct");
  m.add(k_trailer_skill, "move_block_next_to");
  m.add(k_trailer_skill_id, "sk-0123456789abcdef");
  m.add(k_trailer_session, "s-42");
  return m;
}

// What plain git reads from a message: `git interpret-trailers --parse`.
Trailers git_trailers(const std::string& message) {
  skl::testing::TempDir tmp("skl-msg");
  std::string file = tmp / "msg";
  skl::testing::write_file(file, message);
  auto r = skl::testing::run_command("git interpret-trailers --parse < " + skl::testing::shell_quote(file));
  EXPECT_EQ(r.exit_code, 0) << r.output;
  Trailers out;
  size_t start = 0;
  while (start < r.output.size()) {
    size_t nl = r.output.find('\n', start);
    std::string line = r.output.substr(start, nl == std::string::npos ? std::string::npos : nl - start);
    start = nl == std::string::npos ? r.output.size() : nl + 1;
    if (line.empty()) continue;
    auto colon = line.find(": ");
    if (colon == std::string::npos) {
      ADD_FAILURE() << "git printed a line that is not a trailer: " << line;
      continue;
    }
    out.emplace_back(line.substr(0, colon), line.substr(colon + 2));
  }
  return out;
}

TEST(FormatMessage, Layout) {
  EXPECT_EQ(format_message(edit_message()),
            "correct move_block_next_to: leave a 5 mm gap\n"
            "\n"
            "The block touched the reference.\n"
            "Leave a gap of 5 mm.\n"
            "\n"
            "Second paragraph.\n"
            "\n"
            "Skl-Event: correct\n"
            "Skl-Skill: move_block_next_to\n"
            "Skl-Skill-Id: sk-0123456789abcdef\n"
            "Skl-Session: s-42\n");
}

TEST(FormatMessage, NoBody) {
  CommitMessage m;
  m.subject = "init skill repository";
  m.add(k_trailer_event, "init");
  EXPECT_EQ(format_message(m), "init skill repository\n\nSkl-Event: init\n");
}

TEST(FormatMessage, SubjectIsOneLineAndNeverEmpty) {
  CommitMessage m;
  m.subject = "edit foo:\n  a longer\tsubject  ";
  EXPECT_EQ(format_message(m), "edit foo: a longer subject\n");
  m.subject = "";
  EXPECT_EQ(format_message(m), "skl event\n");
}

TEST(FormatMessage, BodyTrimmedAtBothEnds) {
  CommitMessage m;
  m.subject = "s";
  m.body = "\n\n  \nbody text\n\n\n";
  m.add(k_trailer_event, "edit");
  EXPECT_EQ(format_message(m), "s\n\nbody text\n\nSkl-Event: edit\n");
}

TEST(FormatMessage, FirstBodyLineKeepsItsIndentation) {
  CommitMessage m;
  m.subject = "s";
  m.body = "\n  \n    indented code\nplain";
  EXPECT_EQ(format_message(m), "s\n\n    indented code\nplain\n");
  EXPECT_EQ(parse_message(format_message(m)).body, "    indented code\nplain");
}

TEST(FormatMessage, MultiLineValuesAreFolded) {
  CommitMessage m;
  m.subject = "s";
  m.add(k_trailer_result, "  3 passed,\n  1 failed\r\n\tsee log  ");
  ASSERT_EQ(m.trailers.size(), 1u);
  EXPECT_EQ(m.trailers[0].second, "3 passed, 1 failed see log");
  // Values set directly (not through add) are folded when written too.
  m.trailers.emplace_back(k_trailer_model, "gpt\n4o");
  EXPECT_EQ(format_message(m), "s\n\nSkl-Result: 3 passed, 1 failed see log\nSkl-Model: gpt 4o\n");
}

TEST(FormatMessage, EmptyValuesAreDropped) {
  CommitMessage m;
  m.subject = "s";
  m.add(k_trailer_task, "");
  m.add(k_trailer_session, " \n\t ");
  EXPECT_TRUE(m.trailers.empty());
  m.trailers.emplace_back(k_trailer_model, "");
  m.trailers.emplace_back(k_trailer_prompt, "\n");
  m.add(k_trailer_event, "edit");
  EXPECT_EQ(format_message(m), "s\n\nSkl-Event: edit\n");
  m.trailers.clear();
  m.trailers.emplace_back(k_trailer_model, "");
  EXPECT_EQ(format_message(m), "s\n") << "no trailer block for only empty values";
}

TEST(ParseMessage, RoundTrip) {
  CommitMessage m = edit_message();
  CommitMessage back = parse_message(format_message(m));
  EXPECT_EQ(back.subject, m.subject);
  EXPECT_EQ(back.body, m.body);
  EXPECT_EQ(back.trailers, m.trailers);
  EXPECT_EQ(format_message(back), format_message(m));
}

TEST(ParseMessage, RoundTripWithoutBodyOrTrailers) {
  CommitMessage a;
  a.subject = "only a subject";
  CommitMessage back = parse_message(format_message(a));
  EXPECT_EQ(back.subject, "only a subject");
  EXPECT_EQ(back.body, "");
  EXPECT_TRUE(back.trailers.empty());

  CommitMessage b;
  b.subject = "subject";
  b.add(k_trailer_event, "rm");
  back = parse_message(format_message(b));
  EXPECT_EQ(back.body, "");
  EXPECT_EQ(back.trailers, b.trailers);

  CommitMessage c;
  c.subject = "subject";
  c.body = "just a body";
  back = parse_message(format_message(c));
  EXPECT_EQ(back.body, "just a body");
  EXPECT_TRUE(back.trailers.empty());
}

TEST(ParseMessage, Accessors) {
  CommitMessage m;
  m.subject = "merge feature into main";
  m.add(k_trailer_event, "merge");
  m.add(k_trailer_skill, "a");
  m.add(k_trailer_skill, "b");
  CommitMessage back = parse_message(format_message(m));
  EXPECT_EQ(back.trailer(k_trailer_event), "merge");
  EXPECT_EQ(back.trailer(k_trailer_skill), "a");
  EXPECT_EQ(back.trailers_named(k_trailer_skill), (std::vector<std::string>{"a", "b"}));
  EXPECT_EQ(back.trailer(k_trailer_task), "");
  EXPECT_TRUE(back.trailers_named(k_trailer_task).empty());
}

TEST(ParseMessage, PlainGitCommit) {
  CommitMessage m = parse_message("fix typo by hand\n\nI edited the file directly.\n");
  EXPECT_EQ(m.subject, "fix typo by hand");
  EXPECT_EQ(m.body, "I edited the file directly.");
  EXPECT_TRUE(m.trailers.empty());
  EXPECT_EQ(m.trailer(k_trailer_event), "");
}

TEST(ParseMessage, BodyParagraphThatLooksLikeTrailersStaysInTheBody) {
  CommitMessage m;
  m.subject = "correct place_block: leave a gap";
  m.body = "The robot knocked the tower over.\n\nNote: keep 5 mm\nGap: 5 mm";
  m.add(k_trailer_event, "correct");
  m.add(k_trailer_skill, "place_block");
  std::string text = format_message(m);
  CommitMessage back = parse_message(text);
  EXPECT_EQ(back.body, m.body);
  EXPECT_EQ(back.trailers, m.trailers);
  // Plain git agrees: only skl's own block is the trailer block.
  EXPECT_EQ(git_trailers(text), m.trailers);
}

TEST(GitInterpretTrailers, ReadsExactlyTheTrailersSklWrites) {
  CommitMessage m = edit_message();
  m.add(k_trailer_result, "2 passed,\n0 failed");
  m.add(k_trailer_prompt, "sha256:0123abcd");
  m.add(k_trailer_revert_of, "0123456789abcdef0123456789abcdef01234567");
  m.add(k_trailer_renamed_from, "old_name");
  m.add(k_trailer_task, "");  // dropped
  EXPECT_EQ(git_trailers(format_message(m)), m.trailers);
}

TEST(GitInterpretTrailers, AgreesWithParseMessageOnAwkwardBodies) {
  const char* bodies[] = {
      "",
      "one line",
      "Key: value looking body",
      "multi\nline\n\n\nwith blank lines\n  and indentation",
      "a list:\n- first\n- second",
      "# a markdown heading\nand text",
      "trailing spaces   ",
      "---\nlooks like a patch separator",
      "text\n--- a/skills/x.py\n+++ b/skills/x.py",
      "tab\n---\tafter",
      "  ---  \nindented divider",
      "# ------------------------ >8 ------------------------\nscissors",
      "----\nfour dashes are not a divider",
  };
  for (const char* body : bodies) {
    CommitMessage m;
    m.subject = "edit foo: by hand";
    m.body = body;
    m.add(k_trailer_event, "edit");
    m.add(k_trailer_skill, "foo");
    std::string text = format_message(m);
    SCOPED_TRACE("message:\n" + text);
    EXPECT_EQ(git_trailers(text), m.trailers);
    CommitMessage back = parse_message(text);
    EXPECT_EQ(back.trailers, m.trailers);
    std::string want = body;
    while (!want.empty() && (want.back() == ' ' || want.back() == '\n')) want.pop_back();
    EXPECT_EQ(back.body, want) << "the user's text round-trips";
    EXPECT_EQ(format_message(back), text);
  }
}

TEST(GitInterpretTrailers, DividerLinesInTheBodyAreIndentedForGit) {
  CommitMessage m;
  m.subject = "correct pick: see below";
  m.body = "before\n---\nafter";
  m.add(k_trailer_event, "correct");
  EXPECT_EQ(format_message(m), "correct pick: see below\n\nbefore\n ---\nafter\n\nSkl-Event: correct\n");
  EXPECT_EQ(parse_message(format_message(m)).body, "before\n---\nafter");
}

TEST(EventKinds, KnownKinds) {
  for (const char* k : {"init", "propose", "edit", "revert", "merge", "import", "accept", "mv", "rm", "branch"})
    EXPECT_TRUE(is_event_kind(k)) << k;
  EXPECT_FALSE(is_event_kind("bogus"));
  EXPECT_FALSE(is_event_kind(""));
  EXPECT_FALSE(is_event_kind("Edit"));
}

}  // namespace
}  // namespace skl::format
