// The interactive loop's key and line mapping (cli/choice.h), without a terminal.
#include "cli/choice.h"

#include <gtest/gtest.h>

namespace skl::cli {
namespace {

TEST(ChoiceForKey, EveryChoiceHasItsKey) {
  EXPECT_EQ(choice_for_key('a'), Choice::accept);
  EXPECT_EQ(choice_for_key('c'), Choice::correct);
  EXPECT_EQ(choice_for_key('r'), Choice::retry);
  EXPECT_EQ(choice_for_key('h'), Choice::hint);
  EXPECT_EQ(choice_for_key('b'), Choice::back);
  EXPECT_EQ(choice_for_key('p'), Choice::pick);
  EXPECT_EQ(choice_for_key('R'), Choice::rerun);
  EXPECT_EQ(choice_for_key('x'), Choice::abandon);
  EXPECT_EQ(choice_for_key('q'), Choice::quit);
  EXPECT_EQ(choice_for_key('?'), Choice::help);
}

TEST(ChoiceForKey, CaseMattersAndOtherKeysAreUnknown) {
  EXPECT_EQ(choice_for_key('A'), Choice::unknown);
  EXPECT_EQ(choice_for_key('C'), Choice::unknown);
  EXPECT_EQ(choice_for_key('z'), Choice::unknown);
  EXPECT_EQ(choice_for_key(27), Choice::unknown);  // ESC, the start of an arrow key
  EXPECT_EQ(choice_for_key('1'), Choice::unknown);
}

TEST(ChoiceForKey, EndOfInputQuitsAndBlankKeysChooseNothing) {
  EXPECT_EQ(choice_for_key(-1), Choice::quit);
  EXPECT_EQ(choice_for_key(4), Choice::quit);  // Ctrl-D in non-canonical mode
  EXPECT_EQ(choice_for_key('\n'), Choice::none);
  EXPECT_EQ(choice_for_key('\r'), Choice::none);
  EXPECT_EQ(choice_for_key(' '), Choice::none);
}

TEST(ArgOf, WordsAndNumbersAreAskedFor) {
  EXPECT_EQ(arg_of(Choice::correct), ChoiceArg::text);
  EXPECT_EQ(arg_of(Choice::hint), ChoiceArg::text);
  EXPECT_EQ(arg_of(Choice::abandon), ChoiceArg::optional_text);
  EXPECT_EQ(arg_of(Choice::back), ChoiceArg::number);
  EXPECT_EQ(arg_of(Choice::pick), ChoiceArg::number);
  EXPECT_EQ(arg_of(Choice::accept), ChoiceArg::none);
  EXPECT_EQ(arg_of(Choice::retry), ChoiceArg::none);
  EXPECT_STREQ(arg_prompt(Choice::correct), "correction");
}

TEST(ChoiceForLine, TheKeyThenItsArgument) {
  auto c = choice_for_line("c leave a 1 cm gap");
  EXPECT_EQ(c.choice, Choice::correct);
  EXPECT_EQ(c.arg, "leave a 1 cm gap");
  EXPECT_FALSE(c.key);
  auto b = choice_for_line("b   2");
  EXPECT_EQ(b.choice, Choice::back);
  EXPECT_EQ(b.arg, "2");
  EXPECT_EQ(choice_for_line("a").choice, Choice::accept);
  EXPECT_EQ(choice_for_line("a").arg, "");
  EXPECT_EQ(choice_for_line("R").choice, Choice::rerun);
  EXPECT_EQ(choice_for_line("q").choice, Choice::quit);
}

TEST(ChoiceForLine, AWordIsNotItsFirstLetter) {
  EXPECT_EQ(choice_for_line("accept").choice, Choice::unknown);
  EXPECT_EQ(choice_for_line("correct it").choice, Choice::unknown);
  EXPECT_EQ(choice_for_line("z").choice, Choice::unknown);
  EXPECT_EQ(choice_for_line("").choice, Choice::none);
  EXPECT_EQ(choice_for_line(" ").choice, Choice::none);
}

}  // namespace
}  // namespace skl::cli
