// The prompt templates and their renderer (prompts/prompts.h), SHA-256, and the API text the
// prompts document, checked against the runtime's Python sources.
#include "prompts/prompts.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <regex>
#include <set>
#include <sstream>

#include "prompts/embedded.h"
#include "repo_format/sha256.h"
#include "repo_format/json_io.h"

namespace skl {
namespace {

namespace fs = std::filesystem;
using prompts::render;
using prompts::render_template;
using Values = std::map<std::string, std::string>;

const fs::path k_source_root = fs::path(__FILE__).parent_path().parent_path().parent_path();

std::string read(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  EXPECT_TRUE(in) << "cannot read " << p;
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

bool contains(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }

// Every placeholder of the family with a distinct, recognisable value.
Values all_values(const std::string& family) {
  Values v;
  auto names = prompts::placeholders(family);
  if (!names) {
    ADD_FAILURE() << names.error().message;
    return v;
  }
  for (const auto& n : *names) v[n] = "<<" + n + " value>>";
  return v;
}

Values empty_values(const std::string& family) {
  Values v;
  auto names = prompts::placeholders(family);
  if (!names) {
    ADD_FAILURE() << names.error().message;
    return v;
  }
  for (const auto& n : *names) v[n] = "";
  return v;
}

std::string joined(const prompts::RenderedPrompt& rp) {
  std::string s;
  for (const auto& m : rp.messages) s += m.content + "\n";
  return s;
}

// ---- SHA-256 ---------------------------------------------------------------------------------

TEST(PromptSha256, NistVectors) {
  EXPECT_EQ(format::sha256_hex(""), "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
  EXPECT_EQ(format::sha256_hex("abc"), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
  EXPECT_EQ(format::sha256_hex("abcdbcdecdefdefgefghfghighijhijkijkljklmklmnlmnomnopnopq"),
            "248d6a61d20638b8e5c026930c3e6039a33ce45964ff2167f6ecedd419db06c1");
  EXPECT_EQ(format::sha256_hex(std::string(1000000, 'a')),
            "cdc76e5c9914fb9281a1c7e284d73e67f1809a48a497200e046d39ccc7112cd0");
}

TEST(PromptSha256, PaddingBoundaries) {
  // Lengths around the one-block / two-block padding boundary (55, 56 and 63, 64 bytes).
  const std::pair<size_t, const char*> cases[] = {
      {55, "9f4390f8d30c2dd92ec9f095b65e2b9ae9b0a925a5258e241c9f1e910f734318"},
      {56, "b35439a4ac6f0948b6d6f9e3c6af0f5f590ce20f1bde7090ef7970686ec6738a"},
      {63, "7d3e74a05d7db15bce4ad9ec0658ea98e3f06eeecf16b4c6fff2da457ddc2f34"},
      {64, "ffe054fe7ae0cb6dc65c3af9b61d5209f439851db43d0ba5997337df154668eb"},
      {119, "31eba51c313a5c08226adf18d4a359cfdfd8d2e816b13f4af952f7ea6584dcfb"},
      {120, "2f3d335432c70b580af0e8e1b3674a7c020d683aa5f73aaaedfdc55af904c21c"},
  };
  for (const auto& [n, hex] : cases) EXPECT_EQ(format::sha256_hex(std::string(n, 'a')), hex) << n << " bytes";
}

// ---- Families and embedding ------------------------------------------------------------------

TEST(PromptFamilies, AreTheSevenOfTheSpec) {
  EXPECT_EQ(prompts::families(), (std::vector<std::string>{"actor", "bug_fix", "header_generation", "header_refinement",
                                                            "hint_parsing", "skill_learning", "task_setup"}));
}

TEST(PromptFamilies, EmbeddedFilesAreTheSourceFiles) {
  std::set<std::string> on_disk;
  for (const auto& e : fs::directory_iterator(k_source_root / "prompts" / "templates"))
    if (e.path().extension() == ".txt" || e.path().extension() == ".md") on_disk.insert(e.path().filename().string());
  std::set<std::string> embedded;
  for (const auto& f : prompts::embedded_templates()) {
    embedded.insert(std::string(f.name));
    EXPECT_EQ(f.text, read(k_source_root / "prompts" / "templates" / std::string(f.name))) << f.name << " is stale";
  }
  EXPECT_EQ(embedded, on_disk);
  EXPECT_TRUE(std::is_sorted(prompts::embedded_templates().begin(), prompts::embedded_templates().end(),
                             [](const auto& a, const auto& b) { return a.name < b.name; }));
}

TEST(PromptFamilies, PlaceholdersOfEachFamily) {
  auto p = [](const std::string& f) { return *prompts::placeholders(f); };
  using V = std::vector<std::string>;
  EXPECT_EQ(p("actor"), (V{"examples", "hint", "instruction", "scene", "skills"}));
  EXPECT_EQ(p("skill_learning"), (V{"correction", "examples", "hint", "instruction", "outcome", "previous_code",
                                    "prior_tasks", "scene", "skill_name", "skill_source", "skills"}));
  EXPECT_EQ(p("header_generation"), (V{"description", "skills"}));
  EXPECT_EQ(p("header_refinement"), (V{"function_header", "prior_tasks", "refinement"}));
  EXPECT_EQ(p("task_setup"), (V{"description", "instruction"}));
  EXPECT_EQ(p("hint_parsing"), (V{"hint", "skills", "tasks"}));
  EXPECT_EQ(p("bug_fix"), (V{"code", "instruction", "scene", "skill_name", "skills", "traceback"}));
  auto unknown = prompts::placeholders("actr");
  ASSERT_FALSE(unknown);
  EXPECT_EQ(unknown.error().kind, ErrorKind::not_found);
}

// ---- Rendering -------------------------------------------------------------------------------

TEST(PromptRender, EveryFamilyWithAllValues) {
  for (const auto& family : prompts::families()) {
    SCOPED_TRACE(family);
    Values v = all_values(family);
    auto rp = render(family, v);
    ASSERT_TRUE(rp) << rp.error().message;
    ASSERT_EQ(rp->messages.size(), 2u);
    EXPECT_EQ(rp->messages[0].role, "system");
    EXPECT_EQ(rp->messages[1].role, "user");
    std::string all = joined(*rp);
    for (const auto& [name, value] : v) EXPECT_TRUE(contains(all, value)) << name << " is not in the prompt";
    EXPECT_FALSE(contains(all, "{{")) << all;
    EXPECT_FALSE(contains(all, "}}")) << all;
    EXPECT_FALSE(contains(all, "\n\n\n")) << "a run of blank lines:\n" << all;
    for (const auto& m : rp->messages) {
      EXPECT_FALSE(m.content.empty());
      EXPECT_NE(m.content.front(), '\n');
      EXPECT_NE(m.content.back(), '\n');
    }
  }
}

TEST(PromptRender, EveryFamilyWithEmptyOptionalValues) {
  for (const auto& family : prompts::families()) {
    SCOPED_TRACE(family);
    auto rp = render(family, empty_values(family));
    ASSERT_TRUE(rp) << rp.error().message;
    std::string all = joined(*rp);
    EXPECT_FALSE(contains(all, "{{")) << all;
    EXPECT_FALSE(contains(all, "\n\n\n")) << "a run of blank lines:\n" << all;
  }
}

TEST(PromptRender, CodeFamiliesCarryTheApi) {
  std::string api = *prompts::template_file("api.md");
  while (!api.empty() && api.back() == '\n') api.pop_back();
  for (const char* family : {"actor", "skill_learning", "header_generation", "header_refinement", "bug_fix"}) {
    auto rp = render(family, all_values(family));
    ASSERT_TRUE(rp) << rp.error().message;
    EXPECT_TRUE(contains(rp->messages[0].content, api)) << family;
    EXPECT_TRUE(contains(rp->messages[0].content, "put_first_on_second(pick_pose, place_pose)")) << family;
  }
  auto setup = render("task_setup", all_values("task_setup"));
  ASSERT_TRUE(setup);
  EXPECT_TRUE(contains(setup->messages[0].content, "[COUNT] [SIZE] [COLOUR] OBJECT"));  // sim::spec_help()
}

TEST(PromptRender, MissingPlaceholderIsNamedWithItsFile) {
  Values v = all_values("actor");
  v.erase("skills");
  auto rp = render("actor", v);
  ASSERT_FALSE(rp);
  EXPECT_EQ(rp.error().kind, ErrorKind::invalid);
  EXPECT_TRUE(contains(rp.error().message, "no value for placeholder 'skills'")) << rp.error().message;
  EXPECT_TRUE(contains(rp.error().message, "prompts/templates/actor.user.txt line 1")) << rp.error().message;
  EXPECT_TRUE(contains(rp.error().hint, "examples, hint, instruction, scene, skills")) << rp.error().hint;
}

TEST(PromptRender, ValueForNoPlaceholderIsATypo) {
  Values v = all_values("actor");
  v["skils"] = "x";
  auto rp = render("actor", v);
  ASSERT_FALSE(rp);
  EXPECT_EQ(rp.error().kind, ErrorKind::invalid);
  EXPECT_TRUE(contains(rp.error().message, "the value 'skils' fills no placeholder")) << rp.error().message;
}

TEST(PromptRender, BuiltinsTakeNoValue) {
  Values v = all_values("actor");
  v["api"] = "my own api";
  auto rp = render("actor", v);
  ASSERT_FALSE(rp);
  EXPECT_TRUE(contains(rp.error().message, "'api' is filled by the renderer itself")) << rp.error().message;
  EXPECT_EQ(prompts::builtin_placeholders(), (std::vector<std::string>{"api", "spec_help"}));
}

TEST(PromptRender, UnknownFamily) {
  auto rp = render("acter", {});
  ASSERT_FALSE(rp);
  EXPECT_EQ(rp.error().kind, ErrorKind::not_found);
  EXPECT_EQ(rp.error().message, "no prompt family 'acter'");
  EXPECT_TRUE(contains(rp.error().hint, "actor, bug_fix"));
}

TEST(PromptRender, ValuesAreInsertedVerbatimNeverExpanded) {
  Values v = empty_values("actor");
  v["instruction"] = "say('{{skills}}') and {{{{ and f'{x}'";
  v["skills"] = "def f():\n    return {'a': {{1}}}\n\n\n";
  auto rp = render("actor", v);
  ASSERT_TRUE(rp) << rp.error().message;
  EXPECT_TRUE(contains(rp->messages[1].content, "Task: say('{{skills}}') and {{{{ and f'{x}'"));
  // Trailing whitespace of a value goes, so the closing fence follows the code directly.
  EXPECT_TRUE(contains(rp->messages[1].content, "def f():\n    return {'a': {{1}}}\n```")) << rp->messages[1].content;
}

TEST(PromptRender, SectionsAppearOnlyWithAValue) {
  Values v = empty_values("skill_learning");
  v["skill_name"] = "place_next_to";
  v["skill_source"] = "def place_next_to(a, b):\n    \"\"\"Puts a next to b.\"\"\"\n    pass";
  v["instruction"] = "put the blue block left of the red block";
  auto first = render("skill_learning", v);
  ASSERT_TRUE(first) << first.error().message;
  const std::string& u1 = first->messages[1].content;
  EXPECT_FALSE(contains(u1, "correction"));
  EXPECT_FALSE(contains(u1, "previous attempt"));
  EXPECT_FALSE(contains(u1, "Tasks it already solves"));
  EXPECT_TRUE(contains(u1, "Task: put the blue block left of the red block\n\nWrite the complete function 'place_next_to'"))
      << u1;

  v["previous_code"] = "def place_next_to(a, b):\n    pass\n\nplace_next_to(1, 2)\n";
  v["correction"] = "leave a 5 mm gap";
  v["prior_tasks"] = prompts::bullet_list({"put the red block right of the green block"});
  auto second = render("skill_learning", v);
  ASSERT_TRUE(second) << second.error().message;
  const std::string& u2 = second->messages[1].content;
  EXPECT_TRUE(contains(u2, "Your previous attempt:\n\n```python\ndef place_next_to(a, b):\n    pass\n\nplace_next_to(1, 2)\n```"))
      << u2;
  EXPECT_TRUE(contains(u2, "The user's correction: leave a 5 mm gap"));
  EXPECT_TRUE(contains(u2, "they must keep working with your version:\n- put the red block right of the green block"));
  EXPECT_FALSE(contains(u2, "What the robot did"));  // outcome still empty
}

TEST(PromptRender, BugFixAsksForTheShapeOfTheCode) {
  Values v = all_values("bug_fix");
  v["skill_name"] = "stack_blocks";
  auto skill = render("bug_fix", v);
  ASSERT_TRUE(skill);
  EXPECT_TRUE(contains(skill->messages[0].content, "the complete function 'stack_blocks'"));
  EXPECT_FALSE(contains(skill->messages[0].content, "(no def)"));
  v["skill_name"] = "";
  auto flat = render("bug_fix", v);
  ASSERT_TRUE(flat);
  EXPECT_FALSE(contains(flat->messages[0].content, "complete function"));
  EXPECT_TRUE(contains(flat->messages[0].content, "the fixed flat task code (no def)"));
}

// ---- Hashes ----------------------------------------------------------------------------------

TEST(PromptHash, RenderedChangesWithAValueFamilyDoesNot) {
  Values v = all_values("skill_learning");
  auto a = render("skill_learning", v);
  auto b = render("skill_learning", v);
  ASSERT_TRUE(a && b);
  EXPECT_EQ(a->rendered_sha256, b->rendered_sha256);
  EXPECT_EQ(a->family_sha256, b->family_sha256);
  EXPECT_EQ(a->rendered_sha256.size(), 64u);
  v["correction"] = "leave a 6 mm gap";
  auto c = render("skill_learning", v);
  ASSERT_TRUE(c);
  EXPECT_NE(c->rendered_sha256, a->rendered_sha256);
  EXPECT_EQ(c->family_sha256, a->family_sha256);
  EXPECT_EQ(c->family_sha256, *prompts::family_sha256("skill_learning"));
}

TEST(PromptHash, DefinitionsAsDocumented) {
  // family: SHA-256 of the canonical JSON {file: text} of its files and the built-ins it uses.
  format::Json files = {{"actor.system.txt", *prompts::template_file("actor.system.txt")},
                        {"actor.user.txt", *prompts::template_file("actor.user.txt")},
                        {"api.md", *prompts::template_file("api.md")}};
  EXPECT_EQ(*prompts::family_sha256("actor"), format::sha256_hex(files.dump()));
  // rendered: SHA-256 of the canonical JSON array of the messages.
  auto rp = render("actor", all_values("actor"));
  ASSERT_TRUE(rp);
  format::Json messages = format::Json::array();
  for (const auto& m : rp->messages) messages.push_back({{"role", m.role}, {"content", m.content}});
  EXPECT_EQ(rp->rendered_sha256, format::sha256_hex(messages.dump()));
  EXPECT_TRUE(contains(messages.dump(), "[{\"content\":"));  // sorted keys, no spaces
}

TEST(PromptHash, EachFamilyHasItsOwnVersion) {
  std::set<std::string> seen;
  for (const auto& f : prompts::families()) {
    auto h = prompts::family_sha256(f);
    ASSERT_TRUE(h) << f;
    EXPECT_TRUE(seen.insert(*h).second) << f;
  }
}

// ---- The template language -------------------------------------------------------------------

TEST(PromptTemplate, EscapesSectionsAndInvertedSections) {
  auto r = render_template("a {{{{x}} b\n{{#opt}}\nopt: {{opt}}\n{{/opt}}\n{{^opt}}\nno opt\n{{/opt}}\nend {{x}}",
                           {{"opt", ""}, {"x", "X"}}, "t.txt");
  ASSERT_TRUE(r) << r.error().message;
  EXPECT_EQ(*r, "a {{x}} b\nno opt\nend X");
  r = render_template("{{#opt}}\nopt: {{opt}}\n{{#x}}\nx: {{x}}\n{{/x}}\n{{/opt}}\nend", {{"opt", "O\n"}, {"x", "X"}},
                      "t.txt");
  ASSERT_TRUE(r) << r.error().message;
  EXPECT_EQ(*r, "opt: O\nx: X\nend");
}

TEST(PromptTemplate, MalformedTemplatesNameFileAndLine) {
  auto unclosed = render_template("one\n{{#a}}\ntwo", {{"a", "x"}}, "t.txt");
  ASSERT_FALSE(unclosed);
  EXPECT_EQ(unclosed.error().message, "section '{{#a}}' of prompts/templates/t.txt line 2 is never closed");
  auto bad = render_template("one\ntwo {{ Name }}", {}, "t.txt");
  ASSERT_FALSE(bad);
  EXPECT_EQ(bad.error().message, "malformed placeholder '{{ Name }}' in prompts/templates/t.txt line 2");
  auto mismatch = render_template("{{#a}}{{/b}}", {{"a", ""}, {"b", ""}}, "t.txt");
  ASSERT_FALSE(mismatch);
  EXPECT_TRUE(contains(mismatch.error().message, "'{{/b}}' in prompts/templates/t.txt line 1 closes no open section"))
      << mismatch.error().message;
  auto open = render_template("x {{a", {{"a", ""}}, "t.txt");
  ASSERT_FALSE(open);
  EXPECT_EQ(open.error().message, "unclosed '{{' in prompts/templates/t.txt line 1");
}

TEST(PromptTemplate, HelpersFormatValues) {
  EXPECT_EQ(prompts::format_examples({{"stack the blocks", "stack()\n\n"}, {"say hi", "say('hi')"}}),
            "Task: stack the blocks\n```python\nstack()\n```\n\nTask: say hi\n```python\nsay('hi')\n```");
  EXPECT_EQ(prompts::format_examples({}), "");
  EXPECT_EQ(prompts::bullet_list({"a", "b"}), "- a\n- b");
  EXPECT_EQ(prompts::join_sources({"def a():\n    pass\n", "def b():\n    pass"}),
            "def a():\n    pass\n\n\ndef b():\n    pass");
}

// ---- api.md against the runtime's Python ---------------------------------------------------

// The quoted names of `__all__ = [...]` (or a tuple NAME = (...)) in a Python source.
std::vector<std::string> python_list(const std::string& source, const std::string& name) {
  std::regex start(name + R"(\s*=\s*[\[(])");
  std::smatch m;
  EXPECT_TRUE(std::regex_search(source, m, start)) << "no " << name;
  if (m.empty()) return {};
  size_t from = static_cast<size_t>(m.position(0) + m.length(0));
  size_t to = source.find_first_of(")]", from);
  std::string body = source.substr(from, to - from);
  std::vector<std::string> out;
  std::regex quoted(R"(["']([A-Za-z_][A-Za-z0-9_.]*)["'])");
  for (auto it = std::sregex_iterator(body.begin(), body.end(), quoted); it != std::sregex_iterator(); ++it)
    out.push_back((*it)[1].str());
  return out;
}

TEST(PromptApi, DocumentsEveryPrimitiveWithItsSignature) {
  std::string api = *prompts::template_file("api.md");
  std::string primitives = read(k_source_root / "runtime" / "python" / "utils" / "core_primitives.py");
  auto names = python_list(primitives, "__all__");
  ASSERT_GE(names.size(), 14u);
  for (const auto& n : names) EXPECT_TRUE(contains(api, "`" + n)) << "api.md does not document " << n;
  // Each public def's parameter list, exactly as in the source.
  std::regex def(R"(\ndef ([a-z][A-Za-z0-9_]*)\((.*)\):)");
  int defs = 0;
  for (auto it = std::sregex_iterator(primitives.begin(), primitives.end(), def); it != std::sregex_iterator(); ++it) {
    std::string sig = (*it)[1].str() + "(" + (*it)[2].str() + ")";
    EXPECT_TRUE(contains(api, "`" + sig + "`")) << "api.md does not give the signature " << sig;
    ++defs;
  }
  EXPECT_EQ(defs, static_cast<int>(names.size()) - 1);  // every name but RobotError is a def
}

TEST(PromptApi, DocumentsEveryTypeAndAllowedModule) {
  std::string api = *prompts::template_file("api.md");
  auto types = python_list(read(k_source_root / "runtime" / "python" / "utils" / "core_types.py"), "__all__");
  ASSERT_GE(types.size(), 6u);
  for (const auto& t : types) EXPECT_TRUE(contains(api, "`" + t) || t == "np") << "api.md does not document " << t;
  EXPECT_TRUE(contains(api, "`np` (numpy)"));
  auto modules = python_list(read(k_source_root / "runtime" / "python" / "skl_policy.py"), "ALLOWED_MODULES");
  ASSERT_GE(modules.size(), 10u);
  for (const auto& m : modules) {
    std::string last = m.substr(m.rfind('.') + 1);
    EXPECT_TRUE(contains(api, m) || contains(api, last)) << "api.md does not list the allowed module " << m;
  }
}

}  // namespace
}  // namespace skl
