// Prompt templates (SPEC §7): one family per kind of LLM request, each a few plain-text files in
// prompts/templates/ (embedded at build time), rendered by one small renderer. prompts/README.md
// lists the families, their placeholders and the template syntax. Plain data in and out.
#pragma once

#include <map>
#include <string>
#include <string_view>
#include <vector>

#include "repo_format/result.h"

namespace skl::prompts {

struct Message {
  std::string role;  // system | user
  std::string content;
};

struct RenderedPrompt {
  std::string family;
  std::vector<Message> messages;  // the system message first, then the user message
  // The family's version: SHA-256 (hex) of its unrendered template texts, see family_sha256().
  std::string family_sha256;
  // SHA-256 (hex) of the messages as rendered: of the canonical JSON array
  // [{"content": …, "role": …}, …] (sorted keys, no spaces), i.e. exactly what is sent.
  std::string rendered_sha256;
};

// The families, sorted: actor, bug_fix, header_generation, header_refinement, hint_parsing,
// skill_learning, task_setup.
std::vector<std::string> families();

// The placeholders a caller must give values for (sorted), built-ins left out. ErrorKind::not_found
// for an unknown family.
Result<std::vector<std::string>> placeholders(const std::string& family);

// The placeholders the renderer fills itself: api (templates/api.md, SPEC §6.2) and spec_help
// (sim::spec_help(), the compact scene-spec vocabulary). Giving a value for one is an error.
std::vector<std::string> builtin_placeholders();

// Renders a family: every {{name}} replaced by values.at(name) (trailing whitespace of the value
// dropped, so a placeholder on its own line stays one block), sections {{#name}}…{{/name}} kept
// only when the value is not empty, {{^name}}…{{/name}} only when it is. The value is inserted as
// it is: braces in it are never expanded. Errors (ErrorKind::invalid): a placeholder without a
// value, naming it and the template file and line; a value that fills no placeholder (a typo);
// a value for a built-in; ErrorKind::not_found for an unknown family.
Result<RenderedPrompt> render(const std::string& family, const std::map<std::string, std::string>& values);

// Renders one template text with the rules of render() (what render does for each file of a
// family); `name` is the file name errors give. For tests and ad-hoc templates.
Result<std::string> render_template(std::string_view text, const std::map<std::string, std::string>& values,
                                    const std::string& name);

// The family's version: SHA-256 (hex) of the canonical JSON object {file name: text} of its
// unrendered files (its message templates and the built-ins it uses: "api.md", and
// "builtin:spec_help" for the scene-spec vocabulary), keys sorted. It changes exactly when a text
// the family is made of changes.
Result<std::string> family_sha256(const std::string& family);

// An embedded template file's text by name ("api.md", "actor.user.txt"); not_found otherwise.
Result<std::string> template_file(const std::string& name);

// ---- Helpers that format values the way the templates expect ------------------------------

struct Example {
  std::string instruction;
  std::string code;
};

// "Task: <instruction>\n```python\n<code>\n```", blank lines between examples; "" for none.
std::string format_examples(const std::vector<Example>& examples);

// "- <item>" lines; "" for none.
std::string bullet_list(const std::vector<std::string>& items);

// Sources (skills) one after another, two blank lines between them; "" for none.
std::string join_sources(const std::vector<std::string>& sources);

}  // namespace skl::prompts
