// The runtime end to end: namespace, skills, results, errors with file and line.
#include "tests/runtime/fixture.h"

namespace skl::testing {
namespace {

TEST(Runtime, RunsTaskCodeOnTheSimulatorAndReturnsTheFinalScene) {
  auto r = run_code(
      "objs = get_objects()\n"
      "say(f'{len(objs)} objects')\n"
      "put_first_on_second(get_object_pose(objs[0]), get_object_pose(objs[1]))\n"
      "print('done')\n");
  ASSERT_FALSE(r.error) << describe(r);
  ASSERT_EQ(r.final_scene.objects.size(), 2u);
  // The red block is on the blue one.
  EXPECT_NEAR(r.final_scene.objects[0].position[0], 0.60, 0.002);
  EXPECT_NEAR(r.final_scene.objects[0].position[1], 0.20, 0.002);
  EXPECT_NEAR(r.final_scene.objects[0].position[2], 0.059, 0.0015);
  EXPECT_EQ(r.messages, std::vector<std::string>{"2 objects"});
  EXPECT_EQ(r.output, "robot says: 2 objects\ndone\n");
  EXPECT_GT(r.sim_time, 1.0);
}

TEST(Runtime, SkillsTheCodeCallsAreLoadedTransitivelyAndErrorsNameTheirFile) {
  auto inner = skill("lift_report", "def lift_report(obj):\n    \"\"\"Says the object's height.\"\"\"\n"
                                    "    z = get_object_pose(obj).position.z\n    say(f'{obj.id} at {z:.3f}')\n"
                                    "    return 1 / 0 if obj.color == 'blue' else z\n");
  auto outer = skill("report_all", "def report_all():\n    \"\"\"Reports every object.\"\"\"\n"
                                   "    return [lift_report(o) for o in get_objects()]\n");
  auto unused = skill("never_called", "def never_called():\n    \"\"\"Not called.\"\"\"\n    raise RuntimeError('loaded')\n");
  RunOptions o;
  o.skills = {inner, outer, unused};
  auto r = run_code("report_all()\n", two_blocks(), o);
  ASSERT_TRUE(r.error);
  EXPECT_EQ(r.error->type, "ZeroDivisionError");
  EXPECT_EQ(r.error->file, "skills/lift_report.py");
  EXPECT_EQ(r.error->line, 5);
  ASSERT_EQ(r.error->frames.size(), 4u);  // task, report_all, its comprehension, lift_report
  EXPECT_EQ(r.error->frames[0].file, "task.py");
  EXPECT_EQ(r.error->frames[1].file, "skills/report_all.py");
  EXPECT_EQ(r.error->frames.back().text, "return 1 / 0 if obj.color == 'blue' else z");
  EXPECT_EQ(r.skills, (std::vector<std::string>{"lift_report", "report_all"}));
  EXPECT_EQ(r.messages.size(), 2u);
}

TEST(Runtime, UtilsModulesAreImportableWithTheSameNames) {
  auto r = run_code(
      "from utils.core_types import *\n"
      "from utils.core_primitives import get_objects, get_object_pose\n"
      "import utils.core_primitives as cp\n"
      "import numpy as np\n"
      "from scipy.spatial.transform import Rotation\n"
      "assert cp.get_objects is get_objects\n"
      "assert isinstance(Point3D(1, 2, 3), Point3D)\n"
      "say(type(get_object_pose(get_objects()[0]).rotation).__name__)\n");
  ASSERT_FALSE(r.error) << describe(r);
  EXPECT_EQ(r.messages, std::vector<std::string>{"Rotation"});
}

TEST(Runtime, SyntaxErrorsGiveLineAndColumn) {
  auto r = run_code("x = 1\ny = (2,\n");
  ASSERT_TRUE(r.error);
  EXPECT_EQ(r.error->kind, "syntax");
  EXPECT_EQ(r.error->file, "task.py");
  EXPECT_EQ(r.error->line, 2);
  EXPECT_EQ(r.error->column, 5);
  auto bad_skill = skill("broken", "def broken(:\n    pass\n");
  RunOptions o;
  o.skills = {bad_skill};
  r = run_code("broken()\n", two_blocks(), o);
  ASSERT_TRUE(r.error);
  EXPECT_EQ(r.error->kind, "syntax");
  EXPECT_EQ(r.error->file, "skills/broken.py");
  EXPECT_NE(r.error->message.find("skill 'broken' does not compile"), std::string::npos) << r.error->message;
}

TEST(Runtime, AMissingSkillIsNamedWithTheClosestNames) {
  RunOptions o;
  o.skills = {skill("move_block_next_to", "def move_block_next_to(a, b):\n    \"\"\"x\"\"\"\n    pass\n")};
  auto r = run_code("move_blok_next_to(1, 2)\n", two_blocks(), o);
  ASSERT_TRUE(r.error);
  EXPECT_EQ(r.error->type, "NameError");
  EXPECT_NE(r.error->message.find("'move_blok_next_to'"), std::string::npos);
  EXPECT_NE(r.error->message.find("closest: move_block_next_to"), std::string::npos) << r.error->message;
  EXPECT_EQ(r.error->line, 1);
}

TEST(Runtime, RobotErrorsAreAttributedToTheCallingLine) {
  auto r = run_code("x = 1\nmove_end_effector_to(Pose(Point3D(2.0, 0, 0.1)))\n");
  ASSERT_TRUE(r.error);
  EXPECT_EQ(r.error->type, "RobotError");
  EXPECT_NE(r.error->message.find("(2.000, 0.000, 0.100)"), std::string::npos) << r.error->message;
  EXPECT_EQ(r.error->line, 2);
}

TEST(Runtime, TrajectoryComesBackWhenAsked) {
  RunOptions o;
  o.trajectory = true;
  auto r = run_code("put_first_on_second(get_object_pose(get_objects()[0]), Pose(Point3D(0.5, 0, 0.1)))\n",
                    two_blocks(), o);
  ASSERT_FALSE(r.error) << describe(r);
  ASSERT_TRUE(r.trajectory);
  EXPECT_GT(r.trajectory->frames.size(), 100u);
  EXPECT_EQ(r.trajectory->ids, (std::vector<std::string>{"red_block", "blue_block"}));
  EXPECT_NEAR(r.trajectory->frames.back().objects[0].p.x, 0.5, 0.002);
}

TEST(Runtime, QueriesAnsweredFromTheCachedStateAreTheSimulatorsAnswers) {
  // The code process answers pose, box, end-effector, grasp and time queries from the state the
  // simulator sent with its last world-changing call. The same rollout with every query asking
  // the simulator must see exactly the same numbers and end in exactly the same scene.
  const std::string code =
      "objs = get_objects()\n"
      "def look(tag):\n"
      "    for o in objs:\n"
      "        p = get_object_pose(o)\n"
      "        b = get_bbox(o)\n"
      "        say(f'{tag} {o.id} {p.position.x!r} {p.position.y!r} {p.position.z!r} {p.rotation.as_quat().tolist()!r} '\n"
      "            f'{b.minPoint.x!r} {b.maxPoint.z!r} {get_object_size(o)!r} {get_object_color(o)!r}')\n"
      "    e = get_end_effector_pose()\n"
      "    say(f'{tag} ee {e.position.x!r} {e.position.z!r} {check_grasp()!r}')\n"
      "look('start')\n"
      "put_first_on_second(get_object_pose(objs[0]), get_object_pose(objs[1]))\n"
      "look('stacked')\n"
      "move_end_effector_to(Pose(Point3D(0.5, 0.1, 0.2)))\n"
      "look('moved')\n"
      "pick(objs[1])\n"
      "look('picked')\n"
      "try:\n"
      "    move_end_effector_to(Pose(Point3D(3.0, 0.0, 0.2)))\n"
      "except RobotError as e:\n"
      "    say('unreachable')\n"
      "release_end_effector()\n"
      "look('released')\n";
  RunOptions cached, asked;
  asked.cache_queries = false;
  auto a = run_code(code, two_blocks(), cached);
  auto b = run_code(code, two_blocks(), asked);
  ASSERT_FALSE(a.error) << describe(a);
  ASSERT_FALSE(b.error) << describe(b);
  EXPECT_GT(a.messages.size(), 10u);
  EXPECT_EQ(a.messages, b.messages);
  EXPECT_EQ(format::to_json(a.final_scene).dump(), format::to_json(b.final_scene).dump());
  EXPECT_EQ(a.warnings, b.warnings);
}

TEST(Runtime, SourceThatIsNotUtf8IsRefusedNamingItsFile) {
  runtime::RolloutRequest rq;
  rq.scene = two_blocks();
  rq.task = {"", "task.py", "say('ok')\n"};
  rq.skills = {skill("broken", "def broken():\n    return '\xff'\n")};
  auto r = shared_runtime().run(rq);
  ASSERT_FALSE(r) << "a skill that is not UTF-8 was run";
  EXPECT_EQ(r.error().kind, ErrorKind::invalid);
  EXPECT_NE(r.error().message.find("skills/broken.py"), std::string::npos) << r.error().message;
  rq.skills.clear();
  rq.task.code = "say('\xc3')\n";
  r = shared_runtime().run(rq);
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("task.py"), std::string::npos) << r.error().message;
}

TEST(Runtime, ParsingHelpers) {
  auto& rt = shared_runtime();
  auto split = rt.parse("split",
                        "Here is the code:\n"
                        "def stack(a, b):\n    \"\"\"Puts a on b.\"\"\"\n    put_first_on_second(get_object_pose(a), get_object_pose(b))\n\n"
                        "objs = get_objects()\nstack(objs[0], objs[1])\n",
                        "stack");
  ASSERT_TRUE(split);
  // Prose outside a code block is a syntax error for the splitter: the LLM layer extracts code first.
  EXPECT_TRUE(split->contains("error"));
  split = rt.parse("split",
                   "import numpy as np\n"
                   "def stack(a, b):\n    \"\"\"Puts a on b.\"\"\"\n    put_first_on_second(get_object_pose(a), get_object_pose(b))\n\n"
                   "objs = get_objects()\nstack(objs[0], objs[1])\n",
                   "stack");
  ASSERT_TRUE(split);
  EXPECT_EQ(split->at("function"), "stack");
  EXPECT_EQ(split->at("task_code"), "import numpy as np\n\nobjs = get_objects()\nstack(objs[0], objs[1])\n");
  EXPECT_TRUE(split->at("problems").empty());
  auto bad = rt.parse("split", "import os\ndef a():\n    pass\ndef b():\n    pass\nclass C: pass\n", "a");
  ASSERT_TRUE(bad);
  std::string problems = bad->at("problems").dump();
  EXPECT_NE(problems.find("import of 'os' is not allowed"), std::string::npos) << problems;
  EXPECT_NE(problems.find("another function 'b'"), std::string::npos) << problems;
  EXPECT_NE(problems.find("class 'C'"), std::string::npos) << problems;
  auto header = rt.parse("header", "def place(a, b, gap=0.005):\n    \"\"\"Places a next to b.\n\n    More.\"\"\"\n    pass\n");
  ASSERT_TRUE(header);
  EXPECT_EQ(header->at("name"), "place");
  EXPECT_EQ(header->at("signature"), "place(a, b, gap=0.005)");
  EXPECT_EQ(header->at("docstring"), "Places a next to b.\n\nMore.");
  EXPECT_EQ(header->at("header"), "def place(a, b, gap=0.005):\n    \"\"\"Places a next to b.\n\n    More.\"\"\"\n");
  auto calls = rt.parse("calls", "class Foo(Base):\n    pass\nx = (1)\nf'{g(2)}'\nh(k(1))\n");
  ASSERT_TRUE(calls);
  EXPECT_EQ(calls->at("calls"), format::Json::array({"g", "h", "k"}));  // not Base, not a parenthesis
}

// skl import cap-options' conversion of a skill file into one function (docs/IMPORT.md): what
// keeps its meaning moves, what would change is refused with its line.
TEST(Runtime, CapConvertMovesOnlyWhatKeepsItsMeaning) {
  auto& rt = shared_runtime();
  auto ok = rt.parse("cap_convert",
                     "\"\"\"Builds a tower.\"\"\"\nfrom utils.core_primitives import *\nimport numpy as np\nLEVEL = 0.04\n\n"
                     "def _above(p, n):\n    return p + n * LEVEL\n\nif __name__ == '__main__':\n    build(1)\n\n"
                     "def build(blocks):\n    return _above(np.float64(blocks), 1)\n",
                     "build");
  ASSERT_TRUE(ok);
  ASSERT_FALSE(ok->contains("error")) << ok->dump();
  EXPECT_EQ(ok->at("source"),
            "def build(blocks):\n    \"\"\"Builds a tower.\"\"\"\n    import numpy as np\n    LEVEL = 0.04\n"
            "    def _above(p, n):\n        return p + n * LEVEL\n    return _above(np.float64(blocks), 1)\n");
  EXPECT_EQ(ok->at("defs"), format::Json::array({"_above"}));
  std::string conv = ok->at("conversions").dump();
  EXPECT_NE(conv.find("dropped the 'if __name__"), std::string::npos) << conv;
  struct Case {
    const char* code;
    const char* error;  // "" : converted
  };
  for (const Case& c : std::initializer_list<Case>{
           {"_cache = {}\ndef f():\n    return _cache\n", "line 1: module state"},
           {"def f(a):\n    return a\nf(2)\n", "line 3: a top-level expression"},
           {"size = 0.04\ndef f(size):\n    return size\n", "'size' is both module-level and local"},
           {"L = 1\ndef h():\n    return L\ndef f():\n    M = 2\n    return h()\n", ""},
           {"L = 1\ndef h():\n    return M\ndef f():\n    M = 2\n    return h()\n", "'h' reads 'M', which f() binds"},
           {"SP = 0.05\ndef f(s=SP):\n    return s\n", "used by the def line"},
           {"C = 0\ndef f():\n    global C\n    C += 1\n", "'global'"},
           {"N = 1; M = 2\ndef f():\n    return N\n", "two statements share a line"},
           {"def f():\n    return 1\ndef f():\n    return 2\n", "'f' is defined twice"},
           {"X = b'''a\nb'''\ndef f():\n    return X\n", "spanning lines"},
       }) {
    auto r = rt.parse("cap_convert", c.code, "f");
    ASSERT_TRUE(r);
    if (std::string(c.error).empty()) {
      EXPECT_FALSE(r->contains("error")) << c.code << " -> " << r->dump();
      continue;
    }
    ASSERT_TRUE(r->contains("error")) << c.code << " -> " << r->dump();
    std::string e = r->at("error");
    EXPECT_NE(e.find(c.error), std::string::npos) << c.code << " -> " << e;
  }
}

// The cap_options pickle reader runs confined and refuses what is not cap_options' data.
TEST(Runtime, UnpickleRefusesGlobalsAndBadInput) {
  auto& rt = shared_runtime();
  // pickle.dumps(os.system reduced with ("true",), protocol 4)
  const std::string os_system(
      "\x80\x04\x95\x1f\x00\x00\x00\x00\x00\x00\x00\x8c\x05posix\x94\x8c\x06system\x94\x93\x94\x8c\x04true\x94\x85\x94R\x94.",
      42);
  auto r = rt.unpickle("example", os_system);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().kind, ErrorKind::invalid);
  EXPECT_NE(r.error().message.find("posix.system"), std::string::npos) << r.error().message;
  r = rt.unpickle("example", "not a pickle");
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().kind, ErrorKind::invalid);
  r = rt.unpickle("movie", "x");
  ASSERT_FALSE(r);
}

TEST(Runtime, ResultsFromTheChildAreValidated) {
  format::Scene s = two_blocks();
  format::Json good = {{"messages", format::Json::array()}, {"output", ""}, {"sim_time", 1.0},
                       {"final_scene", format::to_json(s)}, {"warnings", format::Json::array()}};
  EXPECT_TRUE(runtime::result_from_json(good, s));
  auto forged = good;
  forged["final_scene"]["objects"][0]["id"] = "ghost";
  auto r = runtime::result_from_json(forged, s);
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("malformed result"), std::string::npos);
  forged = good;
  forged["messages"] = {1, 2};
  EXPECT_FALSE(runtime::result_from_json(forged, s));
  forged = good;
  forged["error"] = {{"kind", "weird"}, {"type", "X"}, {"message", "m"}};
  EXPECT_FALSE(runtime::result_from_json(forged, s));
  forged = good;
  forged["final_scene"]["objects"].erase(1);
  EXPECT_FALSE(runtime::result_from_json(forged, s));
}

}  // namespace
}  // namespace skl::testing
