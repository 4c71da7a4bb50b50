// Parsing LLM answers (prompts/answer.h): code extraction on the shapes models produce, and
// validation with the real runtime's ast helpers (one skl-runtime for the whole test binary).
#include "prompts/answer.h"

#include <gtest/gtest.h>

#include "tests/runtime/fixture.h"

namespace skl {
namespace {

using prompts::extract_code;
using prompts::parse_answer;
using testing::shared_runtime;

bool contains(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }

std::string messages(const prompts::Problems& ps) {
  std::string s;
  for (const auto& p : ps) s += p.message + " | " + p.fix + "\n";
  return s;
}

const char* k_skill =
    "def stack_blocks(top, bottom):\n"
    "    \"\"\"Puts top on bottom.\"\"\"\n"
    "    put_first_on_second(get_object_pose(top), get_object_pose(bottom))\n";
const char* k_task =
    "objs = get_objects()\n"
    "stack_blocks(objs[0], objs[1])\n";

// ---- extract_code ----------------------------------------------------------------------------

TEST(AnswerExtract, PythonFenceWithProseAround) {
  std::string a = std::string("Sure! Here is the code:\n\n```python\n") + k_skill + "\n" + k_task +
                  "```\n\nThis stacks the first block on the second.";
  EXPECT_EQ(extract_code(a), std::string(k_skill) + "\n" + k_task);
}

TEST(AnswerExtract, LanguageNamesAndCase) {
  for (const char* open : {"```py", "```python3", "```Python", "``` python", "```python title=task.py"})
    EXPECT_EQ(extract_code(std::string("x\n") + open + "\nsay('hi')\n```\n"), "say('hi')\n") << open;
}

TEST(AnswerExtract, BareFenceAndNoFence) {
  EXPECT_EQ(extract_code("Code:\n```\nsay('hi')\n```\n"), "say('hi')\n");
  EXPECT_EQ(extract_code("\n\nsay('hi')\nsay('bye')   \n\n"), "say('hi')\nsay('bye')\n");
  EXPECT_EQ(extract_code("    x = 1\n"), "    x = 1\n");  // indentation kept: the parser reports it
  EXPECT_EQ(extract_code(""), "");
  EXPECT_EQ(extract_code("\n  \n"), "");
}

TEST(AnswerExtract, TwoPythonBlocksAreJoinedInOrder) {
  std::string a = std::string("First the skill:\n```python\n") + k_skill + "```\nThen the task:\n```python\n" +
                  k_task + "```\n";
  EXPECT_EQ(extract_code(a), std::string(k_skill) + "\n" + k_task);
}

TEST(AnswerExtract, PythonBlocksWinOverOthers) {
  std::string a = "```python\nsay('hi')\n```\nOutput:\n```\nrobot says: hi\n```\n```json\n{}\n```\n";
  EXPECT_EQ(extract_code(a), "say('hi')\n");
  // No python block: the unlabelled ones, never other languages.
  EXPECT_EQ(extract_code("```json\n{}\n```\n```\nsay('hi')\n```\n"), "say('hi')\n");
  EXPECT_EQ(extract_code("```json\n{\"a\": 1}\n```\n"), "");
  EXPECT_EQ(extract_code("```bash\nrm -rf /\n```\n"), "");
}

TEST(AnswerExtract, TildeFences) {
  EXPECT_EQ(extract_code("~~~python\nsay('hi')\n~~~\n"), "say('hi')\n");
  // A ``` line inside a ~~~ block is content.
  EXPECT_EQ(extract_code("~~~\ns = '''\n```\n'''\n~~~\n"), "s = '''\n```\n'''\n");
}

TEST(AnswerExtract, LongerFenceHoldsAShorterOne) {
  EXPECT_EQ(extract_code("````python\ndoc = \"\"\"\n```\n\"\"\"\n````\n"), "doc = \"\"\"\n```\n\"\"\"\n");
}

TEST(AnswerExtract, IndentedInsideAListItem) {
  std::string a =
      "1. Define the skill:\n"
      "   ```python\n"
      "   def f(a):\n"
      "       \"\"\"Doc.\"\"\"\n"
      "       return a\n"
      "   ```\n"
      "2. Call it:\n"
      "    ```python\n"
      "    f(1)\n"
      "    ```\n";
  EXPECT_EQ(extract_code(a), "def f(a):\n    \"\"\"Doc.\"\"\"\n    return a\n\nf(1)\n");
}

TEST(AnswerExtract, TruncatedAnswerRunsToTheEnd) {
  EXPECT_EQ(extract_code("Here:\n```python\nsay('a')\nsay('b')"), "say('a')\nsay('b')\n");
}

TEST(AnswerExtract, CrlfAndBlankLinesInsideBlocks) {
  EXPECT_EQ(extract_code("```python\r\n\r\nx = 1\r\n\r\ny = 2\r\n\r\n```\r\n"), "x = 1\n\ny = 2\n");
}

TEST(AnswerExtract, InlineTripleBackticksAreNoFence) {
  EXPECT_EQ(extract_code("```say('hi')```\n"), "```say('hi')```\n");
  EXPECT_FALSE(prompts::has_fence("use ```code``` here"));
  EXPECT_TRUE(prompts::has_fence("a\n  ~~~\nb"));
}

TEST(AnswerExtract, Json) {
  auto j = prompts::extract_json("The skills:\n```json\n{\"skills\": [\"a\"], \"tasks\": [], \"advice\": \"\"}\n```\n");
  ASSERT_TRUE(j) << j.error().message;
  EXPECT_EQ(j->at("skills"), format::Json::array({"a"}));
  auto bare = prompts::extract_json("I think it is {\"spec\": \"2 red blocks\"} here.");
  ASSERT_TRUE(bare) << bare.error().message;
  EXPECT_EQ(bare->at("spec"), "2 red blocks");
  auto bad = prompts::extract_json("```json\n{\"spec\": \n```");
  ASSERT_FALSE(bad);
  EXPECT_EQ(bad.error().kind, ErrorKind::invalid);
  EXPECT_TRUE(contains(bad.error().message, "the answer is not JSON")) << bad.error().message;
}

// ---- parse_answer ----------------------------------------------------------------------------

TEST(AnswerParse, SkillAndTaskCode) {
  auto pa = parse_answer(shared_runtime(), std::string("```python\n") + k_skill + "\n" + k_task + "```", "stack_blocks");
  ASSERT_TRUE(pa) << pa.error().message;
  EXPECT_TRUE(pa->ok()) << messages(pa->problems);
  EXPECT_EQ(pa->function_source, k_skill);
  EXPECT_EQ(pa->task_code, k_task);
  EXPECT_EQ(pa->calls, (std::vector<std::string>{"get_object_pose", "get_objects", "put_first_on_second", "stack_blocks"}));
}

TEST(AnswerParse, FlatTaskCode) {
  auto pa = parse_answer(shared_runtime(), std::string("Here:\n```python\n") + k_task + "```\n", "");
  ASSERT_TRUE(pa) << pa.error().message;
  EXPECT_TRUE(pa->ok()) << messages(pa->problems);
  EXPECT_EQ(pa->function_source, "");
  EXPECT_EQ(pa->task_code, k_task);
}

TEST(AnswerParse, AllowedImportsPass) {
  std::string code = std::string("import numpy as np\nfrom utils.core_types import *\nimport math\n") + k_skill + k_task;
  auto pa = parse_answer(shared_runtime(), code, "stack_blocks");
  ASSERT_TRUE(pa);
  EXPECT_TRUE(pa->ok()) << messages(pa->problems);
}

TEST(AnswerParse, SyntaxErrorWithLineAndColumn) {
  auto pa = parse_answer(shared_runtime(), "```python\nx = 1\ny = (2,\nsay('hi')\nz = ]\n```", "");
  ASSERT_TRUE(pa);
  ASSERT_EQ(pa->problems.size(), 1u) << messages(pa->problems);
  const auto& p = pa->problems[0];
  EXPECT_GT(p.line, 1);
  EXPECT_GT(p.column, 0);
  EXPECT_TRUE(contains(p.message, "line " + std::to_string(p.line) + ", column ")) << p.message;
  EXPECT_TRUE(contains(p.message, "syntax error")) << p.message;
  EXPECT_TRUE(contains(p.fix, "valid Python")) << p.fix;
}

TEST(AnswerParse, ProseWithoutAFenceAsksForOne) {
  auto pa = parse_answer(shared_runtime(), std::string("Here is the code you asked for:\n") + k_task, "");
  ASSERT_TRUE(pa);
  ASSERT_EQ(pa->problems.size(), 1u) << messages(pa->problems);
  EXPECT_EQ(pa->problems[0].line, 1);
  EXPECT_TRUE(contains(pa->problems[0].message, "(`Here is the code you asked for:`)")) << pa->problems[0].message;
  EXPECT_TRUE(contains(pa->problems[0].fix, "one ```python fenced block")) << pa->problems[0].fix;
}

TEST(AnswerParse, AnotherFunctionNamedWithItsLine) {
  std::string code = std::string(k_skill) +                                   // lines 1-3
                     "\n"                                                     // 4
                     "\n"                                                     // 5
                     "\n"                                                     // 6
                     "def helper(a):\n    return get_object_pose(a)\n\n" +  // 7-9
                     k_task;
  auto pa = parse_answer(shared_runtime(), "```python\n" + code + "```", "stack_blocks");
  ASSERT_TRUE(pa);
  ASSERT_EQ(pa->problems.size(), 1u) << messages(pa->problems);
  EXPECT_EQ(pa->problems[0].line, 7);
  EXPECT_TRUE(contains(pa->problems[0].message, "line 7: defines another function 'helper'")) << pa->problems[0].message;
  EXPECT_TRUE(contains(pa->problems[0].fix, "Put everything in 'stack_blocks'")) << pa->problems[0].fix;
  std::string reask = prompts::reask_message(pa->problems);
  EXPECT_TRUE(contains(reask, "- Line 7: defines another function 'helper'")) << reask;
  EXPECT_TRUE(contains(reask, "Put everything in 'stack_blocks' (a helper can be a def nested inside it)")) << reask;
  EXPECT_TRUE(contains(reask, "one ```python fenced block")) << reask;
}

TEST(AnswerParse, MissingDefinitionOfTheExpectedName) {
  std::string code = "def stack(a, b):\n    pass\n\nstack(1, 2)\n";
  auto pa = parse_answer(shared_runtime(), code, "stack_blocks");
  ASSERT_TRUE(pa);
  std::string all = messages(pa->problems);
  EXPECT_TRUE(contains(all, "no definition of 'stack_blocks' (functions defined: 'stack')")) << all;
  EXPECT_TRUE(contains(all, "Write the function 'stack_blocks' with exactly that name")) << all;
}

TEST(AnswerParse, ClassAndForbiddenImport) {
  std::string code = std::string("import os\n") + k_skill + "class Helper:\n    pass\n" + k_task;
  auto pa = parse_answer(shared_runtime(), code, "stack_blocks");
  ASSERT_TRUE(pa);
  std::string all = messages(pa->problems);
  EXPECT_EQ(pa->problems.size(), 2u) << all;
  EXPECT_TRUE(contains(all, "line 1: import of 'os' is not allowed")) << all;
  EXPECT_TRUE(contains(all, "Remove the import")) << all;
  EXPECT_TRUE(contains(all, "line 5: defines class 'Helper'")) << all;
}

TEST(AnswerParse, TaskCodeMissingOrNotCallingTheSkill) {
  auto none = parse_answer(shared_runtime(), k_skill, "stack_blocks");
  ASSERT_TRUE(none);
  ASSERT_EQ(none->problems.size(), 1u) << messages(none->problems);
  EXPECT_EQ(none->problems[0].message, "no task code after the function 'stack_blocks'");
  auto other = parse_answer(shared_runtime(), std::string(k_skill) + "say('done')\n", "stack_blocks");
  ASSERT_TRUE(other);
  ASSERT_EQ(other->problems.size(), 1u) << messages(other->problems);
  EXPECT_EQ(other->problems[0].message, "the task code does not call 'stack_blocks'");
  // A call inside the skill itself does not count as the task calling it.
  auto recursive = parse_answer(shared_runtime(),
                                "def stack_blocks(n):\n    if n:\n        stack_blocks(n - 1)\n\nsay('x')\n", "stack_blocks");
  ASSERT_TRUE(recursive);
  EXPECT_EQ(messages(recursive->problems), "the task code does not call 'stack_blocks' | Solve the task by calling "
                                           "'stack_blocks' from the task code, so the task tests the skill.\n");
}

TEST(AnswerParse, FunctionsInFlatTaskCode) {
  std::string code = "say('a')\ndef one():\n    pass\n\ndef two():\n    pass\none()\n";
  auto pa = parse_answer(shared_runtime(), code, "");
  ASSERT_TRUE(pa);
  ASSERT_EQ(pa->problems.size(), 2u) << messages(pa->problems);
  EXPECT_EQ(pa->problems[0].message, "line 2: defines a function 'one'; task code must be flat");
  EXPECT_EQ(pa->problems[1].message, "line 5: defines a function 'two'; task code must be flat");
  EXPECT_TRUE(contains(pa->problems[0].fix, "plain top-level code without def"));
}

TEST(AnswerParse, NoCode) {
  auto json_only = parse_answer(shared_runtime(), "```json\n{}\n```", "");
  ASSERT_TRUE(json_only);
  ASSERT_EQ(json_only->problems.size(), 1u);
  EXPECT_EQ(json_only->problems[0].message, "the answer has no Python code block (only blocks of other languages)");
  auto empty = parse_answer(shared_runtime(), "   \n", "stack_blocks");
  ASSERT_TRUE(empty);
  ASSERT_EQ(empty->problems.size(), 1u);
  EXPECT_EQ(empty->problems[0].message, "the answer holds no code");
}

// ---- The one re-ask --------------------------------------------------------------------------

struct FakeModel {
  std::vector<std::string> answers;  // what ask_again returns, in order
  std::vector<std::string> asked;    // the re-ask messages it got
  std::function<Result<std::string>(const std::string&)> fn() {
    return [this](const std::string& reask) -> Result<std::string> {
      asked.push_back(reask);
      if (asked.size() > answers.size()) return Error::failed("the fake model has no answer left");
      return answers[asked.size() - 1];
    };
  }
};

const std::string k_good = std::string("```python\n") + k_skill + "\n" + k_task + "```";
const std::string k_two_functions =
    std::string("```python\n") + k_skill + "def helper():\n    pass\n" + k_task + "```";

TEST(AnswerReask, AGoodAnswerIsNeverReasked) {
  FakeModel model;
  auto pa = prompts::parse_with_one_reask(shared_runtime(), k_good, "stack_blocks", model.fn());
  ASSERT_TRUE(pa) << pa.error().message;
  EXPECT_TRUE(model.asked.empty());
  EXPECT_EQ(pa->reask, "");
  EXPECT_TRUE(pa->first_problems.empty());
}

TEST(AnswerReask, TheSecondAnswerIsUsedAfterOneReask) {
  FakeModel model{{k_good}, {}};
  auto pa = prompts::parse_with_one_reask(shared_runtime(), k_two_functions, "stack_blocks", model.fn());
  ASSERT_TRUE(pa) << pa.error().message;
  ASSERT_EQ(model.asked.size(), 1u);
  EXPECT_TRUE(contains(model.asked[0], "Line 4: defines another function 'helper'")) << model.asked[0];
  EXPECT_EQ(pa->reask, model.asked[0]);
  ASSERT_EQ(pa->first_problems.size(), 1u);
  EXPECT_EQ(pa->first_problems[0].line, 4);
  EXPECT_TRUE(pa->ok());
  EXPECT_EQ(pa->answer, k_good);
  EXPECT_EQ(pa->function_source, k_skill);
}

TEST(AnswerReask, FailsClearlyWhenTheSecondIsMalformedToo) {
  FakeModel model{{"Sorry, I cannot do that.", "never asked"}, {}};
  auto pa = prompts::parse_with_one_reask(shared_runtime(), k_two_functions, "stack_blocks", model.fn());
  ASSERT_FALSE(pa);
  EXPECT_EQ(model.asked.size(), 1u);
  EXPECT_EQ(pa.error().kind, ErrorKind::failed);
  const std::string& m = pa.error().message;
  EXPECT_TRUE(contains(m, "even after one re-ask")) << m;
  EXPECT_TRUE(contains(m, "first answer: line 4: defines another function 'helper'")) << m;
  EXPECT_TRUE(contains(m, "second answer: line 1")) << m;
  EXPECT_TRUE(contains(m, "Sorry, I cannot do that.")) << m;
  EXPECT_FALSE(pa.error().hint.empty());
}

TEST(AnswerReask, TheModelsOwnErrorPassesThrough) {
  auto pa = prompts::parse_with_one_reask(shared_runtime(), "```python\nx = (\n```", "",
                                          [](const std::string&) -> Result<std::string> {
                                            return Error::environment("cannot reach http://127.0.0.1:9");
                                          });
  ASSERT_FALSE(pa);
  EXPECT_EQ(pa.error().kind, ErrorKind::environment);
  EXPECT_EQ(pa.error().message, "cannot reach http://127.0.0.1:9");
}

// ---- Header answers --------------------------------------------------------------------------

TEST(AnswerHeader, GoodHeader) {
  auto ph = prompts::parse_header_answer(
      shared_runtime(),
      "Here is the header:\n```python\ndef place_next_to(block: TaskObject, reference: TaskObject, gap: float = 0.005):\n"
      "    \"\"\"Places block next to reference.\n\n    gap: metres between them.\n    \"\"\"\n    pass\n```\n");
  ASSERT_TRUE(ph) << ph.error().message;
  EXPECT_TRUE(ph->ok()) << messages(ph->problems);
  EXPECT_EQ(ph->name, "place_next_to");
  EXPECT_EQ(ph->signature, "place_next_to(block: TaskObject, reference: TaskObject, gap: float=0.005)");
  EXPECT_EQ(ph->docstring, "Places block next to reference.\n\ngap: metres between them.");
  EXPECT_EQ(ph->header.substr(0, 18), "def place_next_to(");
}

TEST(AnswerHeader, ProblemsOfHeaders) {
  auto& rt = shared_runtime();
  auto nodoc = prompts::parse_header_answer(rt, "def f(a):\n    pass\n");
  ASSERT_TRUE(nodoc);
  EXPECT_EQ(messages(nodoc->problems).substr(0, 34), "the function 'f' has no docstring ");
  auto two = prompts::parse_header_answer(rt, "def f():\n    \"\"\"A.\"\"\"\n\ndef g():\n    \"\"\"B.\"\"\"\n");
  ASSERT_TRUE(two);
  EXPECT_TRUE(contains(messages(two->problems), "expected one function definition, found 2")) << messages(two->problems);
  auto renamed = prompts::parse_header_answer(rt, "def g():\n    \"\"\"A.\"\"\"\n", "f");
  ASSERT_TRUE(renamed);
  EXPECT_TRUE(contains(messages(renamed->problems), "the function is named 'g', not 'f' | Keep the name 'f'."));
  auto import = prompts::parse_header_answer(rt, "import subprocess\ndef f():\n    \"\"\"A.\"\"\"\n");
  ASSERT_TRUE(import);
  EXPECT_TRUE(contains(messages(import->problems), "import of 'subprocess' is not allowed"));
}

TEST(AnswerHeader, OneReask) {
  FakeModel model{{"```python\ndef f(a):\n    \"\"\"Does f.\"\"\"\n    pass\n```"}, {}};
  auto ph = prompts::parse_header_with_one_reask(shared_runtime(), "def f(a):\n    pass\n", "", model.fn());
  ASSERT_TRUE(ph) << ph.error().message;
  ASSERT_EQ(model.asked.size(), 1u);
  EXPECT_TRUE(contains(model.asked[0], "The function 'f' has no docstring. Add a docstring")) << model.asked[0];
  EXPECT_EQ(ph->docstring, "Does f.");
}

// ---- scene answers (task setup) ----

TEST(SceneAnswer, ASpecIsLaidOutWithTheSeed) {
  auto ps = prompts::parse_scene_answer("Here it is:\n```json\n{\"spec\": \"2 red blocks, 1 zone\"}\n```\n", 7);
  ASSERT_TRUE(ps.ok()) << messages(ps.problems);
  EXPECT_EQ(ps.spec, "2 red blocks, 1 zone");
  ASSERT_EQ(ps.scene.objects.size(), 3u);
  auto again = prompts::parse_scene_answer("{\"spec\": \"2 red blocks, 1 zone\"}", 7);
  EXPECT_EQ(format::canonical(format::to_json(again.scene)), format::canonical(format::to_json(ps.scene)));
}

TEST(SceneAnswer, ObjectsAreReadAndValidated) {
  auto ps = prompts::parse_scene_answer(
      "```json\n{\"objects\": [{\"id\": \"red_block\", \"type\": \"block\", \"color\": \"red\", \"size\": [0.04, 0.04, 0.04],"
      " \"position\": [0.5, 0.0, 0.019], \"quaternion\": [0, 0, 0, 1], \"category\": \"rigid\"}]}\n```", 0);
  ASSERT_TRUE(ps.ok()) << messages(ps.problems);
  ASSERT_EQ(ps.scene.objects.size(), 1u);
  EXPECT_EQ(ps.scene.objects[0].id, "red_block");
  EXPECT_DOUBLE_EQ(ps.scene.objects[0].position[0], 0.5);
  EXPECT_TRUE(ps.spec.empty());
}

TEST(SceneAnswer, MalformedAnswersNameTheProblem) {
  auto prose = prompts::parse_scene_answer("I would put a red block somewhere.", 0);
  ASSERT_FALSE(prose.ok());
  EXPECT_TRUE(contains(prose.problems[0].message, "not JSON")) << messages(prose.problems);
  auto spec = prompts::parse_scene_answer("{\"spec\": \"4 purpel blocks\"}", 0);
  ASSERT_FALSE(spec.ok());
  EXPECT_TRUE(contains(spec.problems[0].message, "the spec \"4 purpel blocks\" does not read")) << messages(spec.problems);
  auto neither = prompts::parse_scene_answer("{\"scene\": []}", 0);
  ASSERT_FALSE(neither.ok());
  EXPECT_TRUE(contains(neither.problems[0].message, "neither \"spec\" nor \"objects\"")) << messages(neither.problems);
  auto bad = prompts::parse_scene_answer(
      "{\"objects\": [{\"id\": \"b\", \"type\": \"block\", \"color\": \"red\", \"size\": [0.04, 0.04, -1],"
      " \"position\": [0.5, 0.0, 0.019], \"quaternion\": [0, 0, 0, 1], \"category\": \"rigid\"}]}", 0);
  EXPECT_FALSE(bad.ok()) << "a negative size does not build";
  auto empty = prompts::parse_scene_answer("{\"objects\": []}", 0);
  EXPECT_FALSE(empty.ok());
}

TEST(SceneAnswer, OneReAskNamingTheProblem) {
  std::string asked;
  auto ps = prompts::parse_scene_with_one_reask("no json here", 1, [&](const std::string& reask) -> Result<std::string> {
    asked = reask;
    return std::string("{\"spec\": \"1 blue block\"}");
  });
  ASSERT_TRUE(static_cast<bool>(ps)) << ps.error().message;
  EXPECT_TRUE(contains(asked, "Your answer could not be used:\n- The answer is not JSON"));
  EXPECT_TRUE(contains(asked, "```json"));
  EXPECT_EQ(ps->reask, asked);
  EXPECT_EQ(ps->scene.objects.size(), 1u);
  auto twice = prompts::parse_scene_with_one_reask("no json", 1, [](const std::string&) -> Result<std::string> {
    return std::string("still none");
  });
  ASSERT_FALSE(static_cast<bool>(twice));
  EXPECT_EQ(twice.error().kind, ErrorKind::failed);
  EXPECT_TRUE(contains(twice.error().message, "even after one re-ask"));
}

}  // namespace
}  // namespace skl
