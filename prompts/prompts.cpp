#include "prompts/prompts.h"

#include <algorithm>
#include <cctype>
#include <string_view>

#include "prompts/embedded.h"
#include "repo_format/sha256.h"
#include "repo_format/json_io.h"
#include "sim/scene_spec.h"

namespace skl::prompts {
namespace {

// Message files are "<family>.<role>.txt"; the roles in the order their messages are sent.
constexpr const char* k_roles[] = {"system", "user"};
constexpr const char* k_templates_dir = "prompts/templates/";

struct Builtin {
  const char* name;      // the placeholder
  const char* hash_key;  // its key in the family's version
};
constexpr Builtin k_builtins[] = {{"api", "api.md"}, {"spec_help", "builtin:spec_help"}};

std::string builtin_text(std::string_view name) {
  if (name == "api") return std::string(*template_file("api.md"));
  if (name == "spec_help") return sim::spec_help();
  throw Fatal("no built-in placeholder '" + std::string(name) + "'");
}

bool is_builtin(std::string_view name) {
  return std::any_of(std::begin(k_builtins), std::end(k_builtins), [&](const Builtin& b) { return name == b.name; });
}

// ---- The template language -------------------------------------------------------------------

struct Node {
  enum Kind { literal, value, section, inverted } kind = literal;
  std::string text;  // literal: the text; otherwise the placeholder's name
  int line = 0;      // where the tag is, 1-based
  std::vector<Node> children;
};

bool valid_name(std::string_view s) {
  if (s.empty() || !(std::islower(static_cast<unsigned char>(s[0])) || s[0] == '_')) return false;
  return std::all_of(s.begin(), s.end(), [](char c) {
    return std::islower(static_cast<unsigned char>(c)) || std::isdigit(static_cast<unsigned char>(c)) || c == '_';
  });
}

Result<std::vector<Node>> parse_template(std::string_view src, const std::string& file) {
  std::vector<Node> root;
  std::vector<Node*> open;  // the sections being filled, innermost last
  auto out = [&]() -> std::vector<Node>& { return open.empty() ? root : open.back()->children; };
  auto add_text = [&](std::string_view t) {
    if (t.empty()) return;
    auto& v = out();
    if (!v.empty() && v.back().kind == Node::literal)
      v.back().text += t;
    else
      v.push_back({Node::literal, std::string(t), 0, {}});
  };
  int line = 1;
  size_t pos = 0;
  auto where = [&] { return k_templates_dir + file + " line " + std::to_string(line); };
  while (pos < src.size()) {
    size_t open_at = src.find("{{", pos);
    std::string_view before = src.substr(pos, open_at == std::string_view::npos ? std::string_view::npos : open_at - pos);
    add_text(before);
    line += static_cast<int>(std::count(before.begin(), before.end(), '\n'));
    if (open_at == std::string_view::npos) break;
    if (src.substr(open_at, 4) == "{{{{") {
      add_text("{{");
      pos = open_at + 4;
      continue;
    }
    size_t close = src.find("}}", open_at + 2);
    if (close == std::string_view::npos) return Error::invalid("unclosed '{{' in " + where());
    std::string_view tag = src.substr(open_at + 2, close - open_at - 2);
    pos = close + 2;
    char sigil = tag.empty() ? '\0' : tag[0];
    std::string_view name = (sigil == '#' || sigil == '^' || sigil == '/') ? tag.substr(1) : tag;
    if (!valid_name(name))
      return Error::invalid("malformed placeholder '{{" + std::string(tag) + "}}' in " + where(),
                            "names are lowercase letters, digits and '_'; write '{{{{' for a literal '{{'");
    if (sigil == '#' || sigil == '^') {
      out().push_back({sigil == '#' ? Node::section : Node::inverted, std::string(name), line, {}});
      open.push_back(&out().back());
    } else if (sigil == '/') {
      if (open.empty() || open.back()->text != name)
        return Error::invalid("'{{/" + std::string(name) + "}}' in " + where() + " closes no open section" +
                              (open.empty() ? "" : " (open: '" + open.back()->text + "')"));
      open.pop_back();
    } else {
      out().push_back({Node::value, std::string(name), line, {}});
    }
    // A section tag takes the newline after it, so a tag on a line of its own leaves no blank line.
    if (sigil == '#' || sigil == '^' || sigil == '/') {
      if (pos < src.size() && src[pos] == '\n') {
        ++pos;
        ++line;
      }
    }
  }
  if (!open.empty())
    return Error::invalid("section '{{#" + open.back()->text + "}}' of " + k_templates_dir + file + " line " +
                          std::to_string(open.back()->line) + " is never closed");
  return root;
}

struct Use {
  std::string file;
  int line = 0;
};

void collect(const std::vector<Node>& nodes, const std::string& file, std::map<std::string, Use>& uses) {
  for (const auto& n : nodes) {
    if (n.kind != Node::literal) uses.emplace(n.text, Use{file, n.line});
    collect(n.children, file, uses);
  }
}

void render_nodes(const std::vector<Node>& nodes, const std::map<std::string, std::string>& values, std::string& out) {
  for (const auto& n : nodes) {
    switch (n.kind) {
      case Node::literal: out += n.text; break;
      case Node::value: out += values.at(n.text); break;
      case Node::section:
        if (!values.at(n.text).empty()) render_nodes(n.children, values, out);
        break;
      case Node::inverted:
        if (values.at(n.text).empty()) render_nodes(n.children, values, out);
        break;
    }
  }
}

std::string rstrip(std::string s) {
  while (!s.empty() && (s.back() == '\n' || s.back() == '\r' || s.back() == ' ' || s.back() == '\t')) s.pop_back();
  return s;
}

std::string strip_newlines(std::string s) {
  s = rstrip(std::move(s));
  size_t b = s.find_first_not_of("\r\n");
  return b == std::string::npos ? std::string() : s.substr(b);
}

// ---- Families --------------------------------------------------------------------------------

struct FamilyFile {
  std::string role, name;
  std::string_view text;
};

std::map<std::string, std::vector<FamilyFile>> family_files() {
  std::map<std::string, std::vector<FamilyFile>> out;
  for (const auto& f : embedded_templates()) {
    std::string name(f.name);
    if (name.size() < 4 || name.substr(name.size() - 4) != ".txt") continue;
    std::string stem = name.substr(0, name.size() - 4);
    size_t dot = stem.rfind('.');
    if (dot == std::string::npos) throw Fatal("prompt template '" + name + "' is not named <family>.<role>.txt");
    std::string role = stem.substr(dot + 1);
    if (std::find(std::begin(k_roles), std::end(k_roles), role) == std::end(k_roles))
      throw Fatal("prompt template '" + name + "' has an unknown role '" + role + "'");
    out[stem.substr(0, dot)].push_back({role, name, f.text});
  }
  for (auto& [family, files] : out) {
    auto rank = [](const FamilyFile& f) {
      return std::find_if(std::begin(k_roles), std::end(k_roles), [&](const char* r) { return f.role == r; }) -
             std::begin(k_roles);
    };
    std::sort(files.begin(), files.end(), [&](const auto& a, const auto& b) { return rank(a) < rank(b); });
  }
  return out;
}

struct ParsedFamily {
  std::vector<FamilyFile> files;
  std::vector<std::vector<Node>> trees;  // one per file
  std::map<std::string, Use> uses;       // every placeholder, where first used
};

Result<ParsedFamily> load_family(const std::string& family) {
  auto all = family_files();
  auto it = all.find(family);
  if (it == all.end()) {
    std::string known;
    for (const auto& [name, files] : all) known += (known.empty() ? "" : ", ") + name;
    return Error::not_found("no prompt family '" + family + "'", "the families are: " + known);
  }
  ParsedFamily pf;
  pf.files = it->second;
  for (const auto& f : pf.files) {
    SKL_TRY(auto tree, parse_template(f.text, f.name));
    collect(tree, f.name, pf.uses);
    pf.trees.push_back(std::move(tree));
  }
  return pf;
}

std::string join(const std::vector<std::string>& v, const std::string& sep) {
  std::string s;
  for (const auto& x : v) s += (s.empty() ? "" : sep) + x;
  return s;
}

std::string version_of(const ParsedFamily& pf) {
  format::Json j = format::Json::object();
  for (const auto& f : pf.files) j[f.name] = std::string(f.text);
  for (const auto& b : k_builtins)
    if (pf.uses.count(b.name)) j[b.hash_key] = builtin_text(b.name);
  return format::sha256_hex(j.dump());
}

// The values to render with: the caller's for every placeholder used, the built-ins' texts, each
// without trailing whitespace. Every missing, unused or built-in value is reported at once.
Result<std::map<std::string, std::string>> fill_values(const std::map<std::string, Use>& uses,
                                                       const std::map<std::string, std::string>& values,
                                                       const std::string& prefix) {
  std::vector<std::string> problems;
  for (const auto& [name, value] : values) {
    if (is_builtin(name))
      problems.push_back("'" + name + "' is filled by the renderer itself and takes no value");
    else if (!uses.count(name))
      problems.push_back("the value '" + name + "' fills no placeholder");
  }
  std::map<std::string, std::string> filled;
  std::vector<std::string> names;
  for (const auto& [name, use] : uses) {
    if (is_builtin(name)) {
      filled[name] = rstrip(builtin_text(name));
      continue;
    }
    names.push_back(name);
    if (auto v = values.find(name); v != values.end())
      filled[name] = rstrip(v->second);
    else
      problems.push_back("no value for placeholder '" + name + "' (" + k_templates_dir + use.file + " line " +
                         std::to_string(use.line) + ")");
  }
  if (!problems.empty())
    return Error::invalid(prefix + join(problems, "; "),
                          names.empty() ? "it has no placeholders" : "its placeholders are: " + join(names, ", "));
  return filled;
}

}  // namespace

std::vector<std::string> families() {
  std::vector<std::string> out;
  for (const auto& [name, files] : family_files()) out.push_back(name);
  return out;
}

std::vector<std::string> builtin_placeholders() {
  std::vector<std::string> out;
  for (const auto& b : k_builtins) out.push_back(b.name);
  return out;
}

Result<std::vector<std::string>> placeholders(const std::string& family) {
  SKL_TRY(auto pf, load_family(family));
  std::vector<std::string> out;
  for (const auto& [name, use] : pf.uses)
    if (!is_builtin(name)) out.push_back(name);
  return out;
}

Result<std::string> template_file(const std::string& name) {
  for (const auto& f : embedded_templates())
    if (f.name == name) return std::string(f.text);
  return Error::not_found("no prompt template file '" + name + "'");
}

Result<std::string> family_sha256(const std::string& family) {
  SKL_TRY(auto pf, load_family(family));
  return version_of(pf);
}

Result<std::string> render_template(std::string_view text, const std::map<std::string, std::string>& values,
                                    const std::string& name) {
  SKL_TRY(auto tree, parse_template(text, name));
  std::map<std::string, Use> uses;
  collect(tree, name, uses);
  SKL_TRY(auto filled, fill_values(uses, values, "prompt template '" + name + "': "));
  std::string content;
  render_nodes(tree, filled, content);
  return strip_newlines(std::move(content));
}

Result<RenderedPrompt> render(const std::string& family, const std::map<std::string, std::string>& values) {
  SKL_TRY(auto pf, load_family(family));
  SKL_TRY(auto filled, fill_values(pf.uses, values, "prompt family '" + family + "': "));
  RenderedPrompt rp;
  rp.family = family;
  format::Json messages = format::Json::array();
  for (size_t i = 0; i < pf.files.size(); ++i) {
    std::string content;
    render_nodes(pf.trees[i], filled, content);
    rp.messages.push_back({pf.files[i].role, strip_newlines(std::move(content))});
    messages.push_back({{"role", rp.messages.back().role}, {"content", rp.messages.back().content}});
  }
  rp.family_sha256 = version_of(pf);
  rp.rendered_sha256 = format::sha256_hex(messages.dump());
  return rp;
}

std::string format_examples(const std::vector<Example>& examples) {
  std::vector<std::string> parts;
  for (const auto& e : examples)
    parts.push_back("Task: " + e.instruction + "\n```python\n" + rstrip(e.code) + "\n```");
  return join(parts, "\n\n");
}

std::string bullet_list(const std::vector<std::string>& items) {
  std::vector<std::string> lines;
  for (const auto& i : items) lines.push_back("- " + i);
  return join(lines, "\n");
}

std::string join_sources(const std::vector<std::string>& sources) {
  std::vector<std::string> parts;
  for (const auto& s : sources) parts.push_back(rstrip(s));
  return join(parts, "\n\n\n");
}

}  // namespace skl::prompts
