// cli/terminal.h: what reaches a terminal from repository content and code output.
#include "cli/terminal.h"

#include <gtest/gtest.h>

#include <string>

namespace skl::cli {
namespace {

using format::Json;

TEST(Visible, KeepsTextNewlinesAndTabs) {
  EXPECT_EQ(visible("def f(x):\n\treturn x  # café, 積み木, 🤖\n"), "def f(x):\n\treturn x  # café, 積み木, 🤖\n");
  EXPECT_EQ(visible(""), "");
}

TEST(Visible, ShowsC0ControlsAndDelInCaretNotation) {
  EXPECT_EQ(visible("\033]0;pwned\007"), "^[]0;pwned^G");
  EXPECT_EQ(visible("a\rb"), "a^Mb");
  EXPECT_EQ(visible(std::string("nul\0x", 5)), "nul^@x");
  EXPECT_EQ(visible("\x01\x1f\x7f"), "^A^_^?");
  EXPECT_EQ(visible("\033[2J\033[8m"), "^[[2J^[[8m");
}

TEST(Visible, ShowsC1Controls) {
  EXPECT_EQ(visible("\xc2\x9b" "31m"), "\\u009b31m");    // CSI
  EXPECT_EQ(visible("\xc2\x80\xc2\x9f"), "\\u0080\\u009f");
  EXPECT_EQ(visible("\xc2\xa0"), "\xc2\xa0");  // U+00A0 is text
}

TEST(Visible, ShowsBytesThatAreNotUtf8) {
  EXPECT_EQ(visible("a\xff" "b"), "a\\xffb");
  EXPECT_EQ(visible("\x9b"), "\\x9b");                  // a lone continuation byte (8-bit CSI)
  EXPECT_EQ(visible("\xc0\xaf"), "\\xc0\\xaf");          // overlong '/'
  EXPECT_EQ(visible("\xed\xa0\x80"), "\\xed\\xa0\\x80");  // a UTF-16 surrogate
  EXPECT_EQ(visible("\xf4\x90\x80\x80"), "\\xf4\\x90\\x80\\x80");  // above U+10FFFF
  EXPECT_EQ(visible("\xe2\x82"), "\\xe2\\x82");          // truncated
  EXPECT_EQ(visible("\xe2\x82\xac"), "\xe2\x82\xac");    // the euro sign
}

TEST(VisibleLine, ShowsNewlinesAndTabsToo) {
  EXPECT_EQ(visible_line("one\ntwo\tthree\033"), "one^Jtwo^Ithree^[");
}

TEST(ForTerminal, ShowsContentButPassesTheCodesColoredAdded) {
  const std::string evil = "\033[31mred\033]0;t\007";
  EXPECT_EQ(for_terminal("x " + evil + "\n"), "x ^[[31mred^[]0;t^G\n");
  // colored() off: no code at all.
  EXPECT_EQ(for_terminal(colored("commit", "\033[33m", false) + " " + evil), "commit ^[[31mred^[]0;t^G");
  // colored() on: its code and the reset get through, the content's codes do not, even inside.
  EXPECT_EQ(for_terminal(colored("commit " + evil, "\033[33m", true) + "\n"),
            "\033[33mcommit ^[[31mred^[]0;t^G\033[0m\n");
  EXPECT_EQ(for_terminal(colored("b", "\033[1;32m", true)), "\033[1;32mb\033[0m");
  // Not an SGR code: colored() leaves the text alone.
  EXPECT_EQ(for_terminal(colored("b", "\033]0;x\007", true)), "b");
}

TEST(ForTerminal, TheMarkIsNotInTheText) {
  std::string c = colored("x", "\033[31m", true);
  // What colored() returns is not what reaches the terminal: the mark is more than an ESC.
  EXPECT_GT(c.size(), std::string("\033[31mx\033[0m").size());
  EXPECT_EQ(for_terminal(c), "\033[31mx\033[0m");
  // The same SGR written by content, without the mark, is shown.
  EXPECT_EQ(for_terminal("\033[31mx\033[0m"), "^[[31mx^[[0m");
}

TEST(JsonText, IsExactAndSafeOnATerminal) {
  Json j = {{"subject", "\033]0;pwned\007\r\x7f\xc2\x9b caf\xc3\xa9"}, {"n", 1}};
  std::string t = json_text(j);
  EXPECT_EQ(t, "{\n  \"n\": 1,\n  \"subject\": \"\\u001b]0;pwned\\u0007\\r\\u007f\\u009b caf\xc3\xa9\"\n}\n");
  EXPECT_EQ(Json::parse(t), j);  // the same value
}

TEST(JsonText, ReplacesBytesThatAreNotUtf8InsteadOfThrowing) {
  Json j = {{"doc", std::string("a\xff" "b")}};
  std::string t;
  ASSERT_NO_THROW(t = json_text(j));
  EXPECT_EQ(Json::parse(t).at("doc").get<std::string>(), "a\xef\xbf\xbd" "b");  // U+FFFD
}

}  // namespace
}  // namespace skl::cli
