// The choices of skl teach's interactive loop (SPEC §8) and how a key, or a line when standard
// input is not a terminal, maps to one. Header-only plain functions, so tests/cli/ can test the
// mapping without a terminal.
#pragma once

#include <string>

namespace skl::cli {

enum class Choice { none, accept, correct, retry, hint, back, pick, rerun, abandon, quit, help, unknown };

// What a choice asks for after its key: nothing, free text (a correction, a hint, a reason) or a
// number (a turn, a candidate). Free text and numbers are read as a line.
enum class ChoiceArg { none, text, optional_text, number };

inline ChoiceArg arg_of(Choice c) {
  switch (c) {
    case Choice::correct:
    case Choice::hint: return ChoiceArg::text;
    case Choice::abandon: return ChoiceArg::optional_text;
    case Choice::back:
    case Choice::pick: return ChoiceArg::number;
    default: return ChoiceArg::none;
  }
}

// The prompt asking for a choice's argument ("correction", "turn").
inline const char* arg_prompt(Choice c) {
  switch (c) {
    case Choice::correct: return "correction";
    case Choice::hint: return "hint";
    case Choice::abandon: return "why (Enter: no reason)";
    case Choice::back: return "back to turn";
    case Choice::pick: return "candidate";
    default: return "";
  }
}

// One key read in non-canonical mode: a accept, c correct, r retry, h hint, b back, p pick,
// R rerun, x abandon, q quit; ? help; Enter, space and tab choose nothing (the prompt is shown
// again); end of input (key < 0) and Ctrl-D (4) quit, so the session stays open; anything else
// is unknown. Keys are case-sensitive: R (rerun) is not r (retry).
inline Choice choice_for_key(int key) {
  switch (key) {
    case 'a': return Choice::accept;
    case 'c': return Choice::correct;
    case 'r': return Choice::retry;
    case 'h': return Choice::hint;
    case 'b': return Choice::back;
    case 'p': return Choice::pick;
    case 'R': return Choice::rerun;
    case 'x': return Choice::abandon;
    case 'q':
    case 4: return Choice::quit;
    case '?': return Choice::help;
    case '\n':
    case '\r':
    case ' ':
    case '\t': return Choice::none;
    default: return key < 0 ? Choice::quit : Choice::unknown;
  }
}

struct LineChoice {
  Choice choice = Choice::none;
  std::string arg;  // the rest of the line after the key, leading blanks removed
  bool key = false; // read as a single key (the argument, if any, is asked for)
};

// One line (the fallback when standard input is not a terminal): the first character is the key
// as above, the rest of the line its argument ("c leave a 1 cm gap", "b 1"). A line longer than
// one key whose second character is not a blank is unknown ("accept" is not 'a' with "ccept").
// An empty line chooses nothing.
inline LineChoice choice_for_line(const std::string& line) {
  LineChoice out;
  if (line.empty()) return out;
  out.choice = choice_for_key(static_cast<unsigned char>(line[0]));
  if (out.choice == Choice::none) return out;
  if (line.size() > 1 && line[1] != ' ' && line[1] != '\t') {
    out.choice = Choice::unknown;
    return out;
  }
  size_t b = line.find_first_not_of(" \t", 1);
  out.arg = b == std::string::npos ? "" : line.substr(b);
  return out;
}

// The line of keys shown before each choice.
inline const char* choices_line() {
  return "[a]ccept  [c]orrect  [r]etry  [h]int  [b]ack  [p]ick  [R]erun  [x] abandon  [q]uit (keep the session)  [?] help";
}

// What each key does, for '?'.
inline const char* choices_help() {
  return "  a  accept: re-run the earlier tasks, record the task, merge the session\n"
         "  c  correct: tell the LLM what to change (asks for the text)\n"
         "  r  retry: regenerate the current attempt\n"
         "  h  hint: name skills or tasks to use (asks for the text)\n"
         "  b  back: continue from an earlier turn (asks for its number)\n"
         "  p  pick: continue with another candidate of this turn (asks for its number)\n"
         "  R  rerun: roll the current attempt out again\n"
         "  x  abandon: close the session without changing the branch\n"
         "  q  quit: leave the session open for 'skl correct', 'skl accept' …\n";
}

}  // namespace skl::cli
