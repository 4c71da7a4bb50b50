// skl completion bash|zsh|fish: a completion script for the shell. The scripts are thin: each asks
// the hidden `skl __complete WORD…` for the candidates of the last word, so one logic (here) serves
// the three shells. It knows the subcommands and their flags from the command tree itself, and
// reads the values of arguments from the repository: skill names, task ids, saved scene names,
// session ids, branches and remotes. Nothing is written; outside a repository there are no values.
#include <algorithm>
#include <cctype>
#include <filesystem>
#include <set>

#include "cli/commands.h"
#include "cli/common.h"
#include "engine/merge.h"
#include "engine/remote.h"
#include "engine/skills.h"
#include "engine/tasks.h"
#include "engine/teach.h"

namespace skl::cli {
namespace {

namespace fs = std::filesystem;

enum class Values { none, skills, tasks, scenes, sessions, branches, remotes, files, choices };

std::string upper(std::string s) {
  for (auto& c : s) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  return s;
}

// What an option's (or a positional's) value is, from its name, its type name and the command.
Values values_of(const CLI::Option* o, const CLI::App* cmd) {
  std::string name = upper(o->get_name(false, true)), type = upper(o->get_type_name());
  std::string where = cmd->get_name();
  if (type.find('|') != std::string::npos || type.find('{') != std::string::npos) return Values::choices;
  // An option's words (an instruction, a message) or numbers; a positional's default type name is
  // TEXT, so its name says what it is.
  if (type == "N" || type == "SEC" || type == "EXPR" || (type == "TEXT" && !o->get_positional())) return Values::none;
  if (name.find("SKILL") != std::string::npos || (where == "mv" && name == "OLD")) return Values::skills;
  if (name.find("SCENE") != std::string::npos || type == "SCENE" || (where == "scene" && name == "NAME")) return Values::scenes;
  if (name.find("TASK") != std::string::npos && type != "FILE") return Values::tasks;
  if (name == "ID") return where == "switch" || where == "session" ? Values::sessions : where == "show" || where == "rm" ? Values::tasks : Values::none;
  if (name.find("BRANCH") != std::string::npos || (where == "switch" && name == "NAME")) return Values::branches;
  if (name.find("REMOTE") != std::string::npos) return Values::remotes;
  if (type == "FILE" || type == "DIR" || type == "PNG" || type == "CASSETTE" || name == "DIR" || name == "FILE" ||
      name.find(".JSON") != std::string::npos || type.find(".JSON") != std::string::npos)
    return Values::files;
  return Values::none;
}

std::vector<std::string> repository_values(Values v) {
  std::vector<std::string> out;
  auto repo = open_repo();
  if (!repo) return out;
  switch (v) {
    case Values::skills:
      if (auto s = engine::skill_sources(*repo))
        for (const auto& x : *s) out.push_back(x.name);
      break;
    case Values::tasks:
      if (auto t = engine::list_tasks(*repo, ""))
        for (const auto& x : *t) out.push_back(x.task.id);
      break;
    case Values::scenes: {
      std::error_code ec;
      for (const auto& e : fs::directory_iterator(repo->workdir() + "scenes", ec))
        if (e.path().extension() == ".json" && !fs::is_symlink(e.symlink_status())) out.push_back(e.path().stem().string());
      break;
    }
    case Values::sessions:
      if (auto s = engine::list_sessions(*repo))
        for (const auto& x : *s)
          if (x.status == "open") out.push_back(x.id);
      break;
    case Values::branches:
      if (auto b = engine::list_branches(*repo))
        for (const auto& x : *b) out.push_back(x.name);
      break;
    case Values::remotes:
      if (auto r = engine::list_remotes(*repo))
        for (const auto& x : *r) out.push_back(x.name);
      break;
    default: break;
  }
  return out;
}

bool takes_value(const CLI::Option* o) { return o->get_type_size() != 0 && !o->get_positional(); }

const CLI::Option* option_named(const CLI::App* app, const std::string& word) {
  for (const CLI::App* a = app; a; a = a->get_parent())
    for (const CLI::Option* o : a->get_options())
      if (!o->get_positional() && o->check_name(word)) return o;
  return nullptr;
}

// The candidates for the last of `words` (the words after "skl"; the last may be empty).
std::vector<std::string> complete(const CLI::App& root, const std::vector<std::string>& words) {
  const CLI::App* cmd = &root;
  size_t positional = 0;
  const CLI::Option* value_of = nullptr;  // the previous word is this option, which takes a value
  for (size_t i = 0; i + 1 < words.size(); ++i) {
    const std::string& w = words[i];
    if (value_of) {
      value_of = nullptr;
      continue;
    }
    if (w == "-C" && cmd == &root && i + 2 < words.size()) globals().dir = words[i + 1];  // values from that repository
    if (w.size() > 1 && w[0] == '-') {
      std::string flag = w.substr(0, w.find('='));
      const CLI::Option* o = option_named(cmd, flag);
      if (o && takes_value(o) && w.find('=') == std::string::npos) value_of = o;
      continue;
    }
    auto subs = cmd->get_subcommands([&](const CLI::App* s) { return s->check_name(w); });
    if (!subs.empty() && positional == 0) {
      cmd = subs.front();
      continue;
    }
    ++positional;
  }
  const std::string& last = words.empty() ? std::string() : words.back();
  std::vector<std::string> out;
  auto values = [&](const CLI::Option* o) {
    Values v = values_of(o, cmd);
    if (v == Values::files) {
      out.push_back("__files__");
      return;
    }
    if (v == Values::choices) {
      // "a|b", or CLI11's "NAME:{a,b}" of a member check
      std::string t = o->get_type_name();
      char sep = '|';
      if (size_t open = t.find('{'); open != std::string::npos) {
        t = t.substr(open + 1, t.find('}', open) - open - 1);
        sep = ',';
      }
      for (size_t a = 0, b; a <= t.size(); a = b + 1) {
        b = t.find(sep, a);
        if (b == std::string::npos) b = t.size();
        if (b > a) out.push_back(t.substr(a, b - a));
      }
      return;
    }
    for (auto& x : repository_values(v)) out.push_back(x);
    if (v == Values::scenes) out.push_back("__files__");
  };
  if (value_of) {
    values(value_of);
  } else if (!last.empty() && last[0] == '-') {
    for (const CLI::App* a = cmd; a; a = a->get_parent())
      for (const CLI::Option* o : a->get_options()) {
        if (o->get_positional()) continue;
        for (const auto& l : o->get_lnames()) out.push_back("--" + l);
        for (const auto& s : o->get_snames()) out.push_back("-" + s);
      }
  } else {
    auto subs = cmd->get_subcommands([](const CLI::App* s) { return !s->get_name().empty() && s->get_group() != ""; });
    if (!subs.empty() && positional == 0) {
      for (const CLI::App* s : subs)
        if (s->get_name().rfind("__", 0) != 0) out.push_back(s->get_name());
    } else {
      std::vector<const CLI::Option*> pos;
      for (const CLI::Option* o : cmd->get_options())
        if (o->get_positional()) pos.push_back(o);
      if (positional < pos.size()) values(pos[positional]);
      else if (!pos.empty() && pos.back()->get_items_expected_max() > 1) values(pos.back());
    }
  }
  std::vector<std::string> kept;
  std::set<std::string> seen;
  bool files = false;
  for (const auto& x : out) {
    if (x == "__files__") {
      files = true;
      continue;
    }
    if (x.rfind(last, 0) == 0 && seen.insert(x).second) kept.push_back(x);
  }
  std::sort(kept.begin(), kept.end());
  if (files) kept.push_back("__files__");  // and files: the shell completes them
  return kept;
}

constexpr const char* k_bash = R"(# bash completion for skl (skl completion bash)
_skl() {
  local cur=${COMP_WORDS[COMP_CWORD]} line
  COMPREPLY=()
  while IFS= read -r line; do
    if [ "$line" = __files__ ]; then
      while IFS= read -r line; do COMPREPLY+=("$line"); done < <(compgen -f -- "$cur")
      compopt -o filenames 2>/dev/null
    else
      COMPREPLY+=("$line")
    fi
  done < <(skl __complete "${COMP_WORDS[@]:1:COMP_CWORD}" 2>/dev/null)
}
complete -F _skl skl
)";

constexpr const char* k_zsh = R"(#compdef skl
# zsh completion for skl (skl completion zsh)
_skl() {
  local -a found
  local line files=0
  for line in "${(@f)$(skl __complete "${(@)words[2,CURRENT]}" 2>/dev/null)}"; do
    if [[ $line == __files__ ]]; then files=1; elif [[ -n $line ]]; then found+=("$line"); fi
  done
  (( ${#found} )) && compadd -a found
  (( files )) && _files
  return 0
}
if [[ $zsh_eval_context[-1] == loadautofunc ]]; then _skl "$@"; else compdef _skl skl; fi
)";

constexpr const char* k_fish = R"(# fish completion for skl (skl completion fish)
function __skl_complete
    set -l words (commandline -opc) (commandline -ct)
    for line in (skl __complete $words[2..-1] 2>/dev/null)
        if test "$line" = __files__
            __fish_complete_path (commandline -ct)
        else
            echo $line
        end
    end
end
complete -c skl -f -a '(__skl_complete)'
)";

struct CompletionOptions {
  std::string shell;
  std::vector<std::string> words;
};

}  // namespace

void setup_completion(CLI::App& app) {
  auto o = std::make_shared<CompletionOptions>();
  auto* cmd = add_command(app, "completion", "Print the shell completion script for bash, zsh or fish", o, [](const CompletionOptions& x) {
    out(x.shell == "bash" ? k_bash : x.shell == "zsh" ? k_zsh : k_fish);
    return 0;
  });
  cmd->add_option("SHELL", o->shell, "bash, zsh or fish")->required()->check(CLI::IsMember({"bash", "zsh", "fish"}))->type_name("bash|zsh|fish");
  cmd->footer(
      "Load it for this shell with 'source <(skl completion bash)', or install it: the Debian package puts the bash script in "
      "/usr/share/bash-completion/completions/skl, zsh's in /usr/share/zsh/vendor-completions/_skl, fish's in "
      "/usr/share/fish/vendor_completions.d/skl.fish.");
}

int run_complete(const CLI::App& root, std::vector<std::string> words) {
  if (words.empty()) words.push_back("");
  for (const auto& c : complete(root, words)) out(c + "\n");
  return 0;
}

}  // namespace skl::cli
