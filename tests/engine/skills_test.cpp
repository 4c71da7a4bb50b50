#include "engine/skills.h"

#include <gtest/gtest.h>

#include <filesystem>

#include "engine/index.h"
#include "engine/merge.h"
#include "tests/engine/fixture.h"

namespace skl::engine {
namespace {

using skl::testing::fails_with;
using skl::testing::must;
using skl::testing::read_file;
using skl::testing::skill_source;
using skl::testing::write_file;

class SkillsTest : public skl::testing::RepoTest {
 protected:
  SkillVersion show(const std::string& text) {
    return must(resolve_skill(repo(), must(parse_skill_ref(text), "parse")), "resolve");
  }
  // A commit with any event kind, made through the engine's write path (the events teaching will
  // write: generate, correct, accept, import …).
  std::string commit_event(const std::string& event, const std::string& name, const std::string& source) {
    std::string out;
    Status st = impl().write_op(event, event + " " + name, [&](Writer& w) -> Status {
      format::CommitMessage m;
      m.subject = event + " " + name;
      m.add(format::k_trailer_event, event);
      m.add(format::k_trailer_skill, name);
      SKL_TRY(git_oid id, w.commit({{format::skill_source_path(name), source}}, m));
      out = git::hex(id);
      return ok();
    });
    if (!st) throw std::runtime_error(st.error().message);
    return out;
  }
  // A commit by plain git in the working tree, without any Skl-* trailer.
  void plain_git_edit(const std::string& path, const std::string& content) {
    write_file(dir() + "/" + path, content);
    auto r = git("commit -q -a -m 'hand edit with plain git'");
    ASSERT_EQ(r.exit_code, 0) << r.output;
  }
};

// ---- propose ------------------------------------------------------------------------------------

TEST_F(SkillsTest, ProposeWritesBothFilesAndTrailers) {
  std::string before = head();
  auto c = must(propose_skill(repo(), "move_block", skill_source("move_block", "...", "Moves a block."), "needed for stacking"));
  EXPECT_EQ(c.commit, head());
  EXPECT_EQ(parents_of(c.commit), std::vector<std::string>{before});
  EXPECT_EQ(c.subject, "propose move_block: needed for stacking");
  EXPECT_EQ(*file_at("skills/move_block.py"), skill_source("move_block", "...", "Moves a block."));
  auto meta = format::skill_meta_from_json(format::Json::parse(*file_at("skills/move_block.json")), "m");
  ASSERT_TRUE(meta) << meta.error().message;
  EXPECT_TRUE(format::is_skill_id(meta->id));
  EXPECT_EQ(meta->name, "move_block");
  EXPECT_EQ(meta->status, format::SkillStatus::proposed);
  EXPECT_EQ(meta->description, "Moves a block.");
  EXPECT_EQ(*file_at("skills/move_block.json"), format::canonical(format::to_json(*meta)));

  auto msg = format::parse_message(message_of(c.commit));
  EXPECT_EQ(msg.subject, "propose move_block: needed for stacking");
  EXPECT_EQ(msg.body, "needed for stacking");
  EXPECT_EQ(msg.trailer(format::k_trailer_event), "propose");
  EXPECT_EQ(msg.trailer(format::k_trailer_skill), "move_block");
  EXPECT_EQ(msg.trailer(format::k_trailer_skill_id), meta->id);
  // The working tree follows.
  EXPECT_EQ(read_file(dir() + "/skills/move_block.py"), *file_at("skills/move_block.py"));
}

TEST_F(SkillsTest, ProposeRejectsBadInputAndChangesNothing) {
  propose("pick");
  std::string before = head();
  EXPECT_TRUE(fails_with(propose_skill(repo(), "pick", skill_source("pick"), ""), ErrorKind::invalid,
                         "a skill named 'pick' already exists"));
  EXPECT_TRUE(fails_with(propose_skill(repo(), "1pick", skill_source("1pick"), ""), ErrorKind::invalid,
                         "invalid skill name '1pick'"));
  EXPECT_TRUE(fails_with(propose_skill(repo(), "place", "def place(obj):\n    pass\n", ""), ErrorKind::invalid,
                         "the header of 'place' has no docstring"));
  EXPECT_TRUE(fails_with(propose_skill(repo(), "place", skill_source("put"), ""), ErrorKind::invalid,
                         "no top-level 'def place(' in the source"));
  EXPECT_EQ(head(), before);
  EXPECT_FALSE(std::filesystem::exists(dir() + "/skills/place.py"));
}

// ---- edit ---------------------------------------------------------------------------------------

TEST_F(SkillsTest, EditMakesANewRevision) {
  propose("pick");
  auto c = edit("pick", "return 1", "first body");
  EXPECT_EQ(c.subject, "edit pick: first body");
  EXPECT_EQ(*file_at("skills/pick.py"), skill_source("pick", "return 1"));
  auto meta = format::skill_meta_from_json(format::Json::parse(*file_at("skills/pick.json")), "m");
  ASSERT_TRUE(meta);
  EXPECT_EQ(meta->status, format::SkillStatus::implemented);
  EXPECT_EQ(format::parse_message(message_of(c.commit)).trailer(format::k_trailer_event), "edit");
  auto nobody = edit("pick", "return 2");
  EXPECT_EQ(nobody.subject, "edit pick: new revision by hand");
}

TEST_F(SkillsTest, EditRefusals) {
  propose("pick");
  edit("pick", "return 1");
  std::string before = head();
  EXPECT_TRUE(fails_with(edit_skill(repo(), "pick", skill_source("pick", "return 1"), "", std::nullopt),
                         ErrorKind::invalid, "nothing changed"));
  EXPECT_TRUE(fails_with(edit_skill(repo(), "nosuch", skill_source("nosuch"), "", std::nullopt), ErrorKind::not_found,
                         "no skill named 'nosuch'"));
  EXPECT_TRUE(fails_with(edit_skill(repo(), "pick", skill_source("place"), "", std::nullopt), ErrorKind::invalid,
                         "no top-level 'def pick('"));
  // Another operation changed the skill since this edit started: refused with a retry hint.
  auto stale = edit_skill(repo(), "pick", skill_source("pick", "return 3"), "", skill_source("pick", "return 0"));
  ASSERT_TRUE(fails_with(stale, ErrorKind::conflict, "was changed by another operation since this edit started"));
  EXPECT_NE(stale.error().hint.find("retry"), std::string::npos) << stale.error().hint;
  EXPECT_EQ(head(), before);
  // With the right starting point it goes through.
  must(edit_skill(repo(), "pick", skill_source("pick", "return 3"), "", skill_source("pick", "return 1")));
  EXPECT_EQ(*file_at("skills/pick.py"), skill_source("pick", "return 3"));
}

TEST_F(SkillsTest, EditNormalisesTheFinalNewline) {
  propose("pick");
  must(edit_skill(repo(), "pick", "def pick(obj):\n    return 1", "", std::nullopt));
  EXPECT_EQ(*file_at("skills/pick.py"), "def pick(obj):\n    return 1\n");
  EXPECT_TRUE(fails_with(edit_skill(repo(), "pick", "def pick(obj):\n    return 1\n\n\n", "", std::nullopt),
                         ErrorKind::invalid, "nothing changed"));
}

// ---- versions -----------------------------------------------------------------------------------

TEST_F(SkillsTest, VersionsCountOnlyImplementationEvents) {
  propose("grip");
  SkillVersion v0 = show("grip");
  EXPECT_EQ(v0.version, 0);
  EXPECT_EQ(v0.version_count, 0);
  EXPECT_TRUE(fails_with(resolve_skill(repo(), {"grip", "1"}), ErrorKind::not_found, "has 0 versions; there is no version 1"));

  edit("grip", "return 1");                                          // @1 edit
  commit_event("generate", "grip", skill_source("grip", "return 'g'"));  // not a version
  commit_event("correct", "grip", skill_source("grip", "return 'c'"));   // not a version
  commit_event("accept", "grip", skill_source("grip", "return 2"));      // @2 accept
  must(move_skill(repo(), "grip", "grasp", ""));                     // mv: not a version
  plain_git_edit("skills/grasp.py", skill_source("grasp", "return 3"));  // @3 plain git
  commit_event("import", "grasp", skill_source("grasp", "return 4"));    // @4 import
  must(revert_skill(repo(), {"grasp", "1"}, "back to the first"));   // @5 revert
  must(remove_skill(repo(), "grasp", ""));                           // rm: not a version
  must(revert_skill(repo(), {"grasp", ""}, ""));                     // @6 revert (restores it)

  SkillVersion now = show("grasp");
  EXPECT_EQ(now.version_count, 6);
  EXPECT_EQ(now.version, 6);
  EXPECT_EQ(now.event, "revert");
  struct Want {
    int n;
    std::string event, source;
  };
  for (const Want& w : {Want{1, "edit", skill_source("grip", "return 1")}, Want{2, "accept", skill_source("grip", "return 2")},
                        Want{3, "", skill_source("grasp", "return 3")}, Want{4, "import", skill_source("grasp", "return 4")},
                        Want{5, "revert", skill_source("grasp", "return 1")}, Want{6, "revert", skill_source("grasp", "return 1")}}) {
    SCOPED_TRACE("version " + std::to_string(w.n));
    SkillVersion v = show("grasp@" + std::to_string(w.n));
    EXPECT_EQ(v.version, w.n);
    EXPECT_EQ(v.event, w.event);
    EXPECT_EQ(v.source, w.source);
    EXPECT_EQ(v.version_commit, v.commit);
  }
  EXPECT_TRUE(fails_with(resolve_skill(repo(), {"grasp", "7"}), ErrorKind::not_found, "has 6 versions; there is no version 7"));
  EXPECT_TRUE(fails_with(resolve_skill(repo(), {"grasp", "0"}), ErrorKind::not_found, "there is no version 0"));
}

TEST_F(SkillsTest, VersionAtACommitBetweenVersions) {
  propose("grip");
  auto v1 = edit("grip", "return 1");
  std::string gen = commit_event("generate", "grip", skill_source("grip", "return 'g'"));
  SkillVersion at_gen = show("grip@" + gen);
  EXPECT_EQ(at_gen.commit, gen);
  EXPECT_EQ(at_gen.source, skill_source("grip", "return 'g'"));
  EXPECT_EQ(at_gen.version, 1) << "a generated revision is still after version 1";
  EXPECT_EQ(at_gen.version_commit, v1.commit);
}

// ---- mv -----------------------------------------------------------------------------------------

TEST_F(SkillsTest, MoveKeepsTheIdAndTheHistory) {
  propose("move_block");
  edit("move_block", "return 1");
  edit("move_block", "return 2");
  std::string id = show("move_block").id;
  auto c = must(move_skill(repo(), "move_block", "move_next_to", "clearer name"));
  EXPECT_EQ(c.subject, "mv move_block move_next_to: clearer name");
  auto msg = format::parse_message(message_of(c.commit));
  EXPECT_EQ(msg.trailer(format::k_trailer_event), "mv");
  EXPECT_EQ(msg.trailer(format::k_trailer_skill), "move_next_to");
  EXPECT_EQ(msg.trailer(format::k_trailer_renamed_from), "move_block");
  EXPECT_EQ(msg.trailer(format::k_trailer_skill_id), id);

  EXPECT_FALSE(file_at("skills/move_block.py"));
  EXPECT_FALSE(file_at("skills/move_block.json"));
  EXPECT_EQ(*file_at("skills/move_next_to.py"), skill_source("move_next_to", "return 2"));
  EXPECT_FALSE(std::filesystem::exists(dir() + "/skills/move_block.py"));
  EXPECT_EQ(read_file(dir() + "/skills/move_next_to.py"), skill_source("move_next_to", "return 2"));

  SkillVersion now = show("move_next_to");
  EXPECT_EQ(now.id, id);
  EXPECT_EQ(now.name, "move_next_to");
  EXPECT_EQ(now.version_count, 2);
  EXPECT_EQ(now.version, 2);
  EXPECT_EQ(show("move_next_to@1").source, skill_source("move_block", "return 1"));
}

TEST_F(SkillsTest, MoveRefusalsAndCallerWarning) {
  propose("pick");
  propose("place");
  must(edit_skill(repo(), "place", skill_source("place", "pick(obj)"), "", std::nullopt));
  repo().take_warnings();
  std::string before = head();
  EXPECT_TRUE(fails_with(move_skill(repo(), "pick", "place", ""), ErrorKind::invalid, "a skill named 'place' already exists"));
  EXPECT_TRUE(fails_with(move_skill(repo(), "nosuch", "other", ""), ErrorKind::not_found, "no skill named 'nosuch'"));
  EXPECT_TRUE(fails_with(move_skill(repo(), "pick", "pick", ""), ErrorKind::invalid, "already has that name"));
  EXPECT_TRUE(fails_with(move_skill(repo(), "pick", "not-valid", ""), ErrorKind::invalid, "invalid skill name"));
  EXPECT_EQ(head(), before);
  must(move_skill(repo(), "pick", "grab", ""));
  auto warnings = repo().take_warnings();
  ASSERT_EQ(warnings.size(), 1u);
  EXPECT_EQ(warnings[0].message, "skill 'place' still calls 'pick'");
}

// ---- rm and revert --------------------------------------------------------------------------------

TEST_F(SkillsTest, RemoveThenRevertRestoresTheId) {
  propose("stack");
  edit("stack", "return 1");
  edit("stack", "return 2");
  std::string id = show("stack").id;
  auto rm = must(remove_skill(repo(), "stack", "not needed"));
  EXPECT_EQ(rm.subject, "rm stack: not needed");
  EXPECT_FALSE(file_at("skills/stack.py"));
  EXPECT_FALSE(file_at("skills/stack.json"));
  EXPECT_FALSE(std::filesystem::exists(dir() + "/skills/stack.py"));
  EXPECT_TRUE(fails_with(resolve_skill(repo(), {"stack", ""}), ErrorKind::not_found, "no skill named 'stack'"));
  EXPECT_TRUE(fails_with(remove_skill(repo(), "stack", ""), ErrorKind::not_found, "no skill named 'stack'"));
  // Its history stays reachable.
  EXPECT_EQ(show("stack@1").source, skill_source("stack", "return 1"));

  auto rev = must(revert_skill(repo(), {"stack", ""}, ""));
  SkillVersion back = show("stack");
  EXPECT_EQ(back.id, id);
  EXPECT_EQ(back.source, skill_source("stack", "return 2")) << "restores the last version";
  EXPECT_EQ(back.status, "implemented");
  EXPECT_EQ(back.version, 3);
  EXPECT_EQ(format::parse_message(message_of(rev.commit)).trailer(format::k_trailer_skill_id), id);
  EXPECT_EQ(read_file(dir() + "/skills/stack.py"), skill_source("stack", "return 2"));
}

TEST_F(SkillsTest, RevertDefaultsToTheVersionBeforeTheCurrentOne) {
  propose("pick");
  auto v1 = edit("pick", "return 1");
  edit("pick", "return 2");
  auto r = must(revert_skill(repo(), {"pick", ""}, "2 broke stacking"));
  EXPECT_EQ(r.subject, "revert pick: 2 broke stacking");
  EXPECT_EQ(*file_at("skills/pick.py"), skill_source("pick", "return 1"));
  auto msg = format::parse_message(message_of(r.commit));
  EXPECT_EQ(msg.trailer(format::k_trailer_event), "revert");
  EXPECT_EQ(msg.trailer(format::k_trailer_revert_of), v1.commit);
  EXPECT_EQ(show("pick").version, 3);
  // History is never rewritten: the version commits are ancestors of the revert.
  EXPECT_EQ(parents_of(r.commit).size(), 1u);
  EXPECT_EQ(show("pick@2").source, skill_source("pick", "return 2"));
}

TEST_F(SkillsTest, RevertAfterRenameUsesTheCurrentName) {
  propose("pick");
  edit("pick", "return 1");
  edit("pick", "return 2");
  must(move_skill(repo(), "pick", "grab", ""));
  // The rename is not a version: the default target is still version 1.
  must(revert_skill(repo(), {"grab", ""}, ""));
  EXPECT_EQ(*file_at("skills/grab.py"), skill_source("grab", "return 1"));
  EXPECT_FALSE(file_at("skills/pick.py"));
}

TEST_F(SkillsTest, RevertRestoresARemovedSkillUnderTheNameItWasRemovedWith) {
  propose("pick");
  edit("pick", "return 1");
  must(move_skill(repo(), "pick", "grab", ""));
  std::string id = show("grab").id;
  must(remove_skill(repo(), "grab", ""));
  must(revert_skill(repo(), {"grab", ""}, ""));
  SkillVersion back = show("grab");
  EXPECT_EQ(back.id, id);
  EXPECT_EQ(back.name, "grab");
  EXPECT_EQ(*file_at("skills/grab.py"), skill_source("grab", "return 1"));
  EXPECT_FALSE(file_at("skills/pick.py"));
}

TEST_F(SkillsTest, RevertRefusals) {
  propose("pick");
  EXPECT_TRUE(fails_with(revert_skill(repo(), {"pick", ""}, ""), ErrorKind::invalid, "has no earlier version"));
  edit("pick", "return 1");
  EXPECT_TRUE(fails_with(revert_skill(repo(), {"pick", ""}, ""), ErrorKind::invalid, "has no earlier version"));
  EXPECT_TRUE(fails_with(revert_skill(repo(), {"pick", "1"}, ""), ErrorKind::invalid, "nothing to revert"));
  EXPECT_TRUE(fails_with(revert_skill(repo(), {"nosuch", ""}, ""), ErrorKind::not_found, "no skill named 'nosuch'"));
}

// ---- resolve_skill ------------------------------------------------------------------------------

TEST_F(SkillsTest, ResolveByCommitBranchAndVersion) {
  propose("pick");
  auto v1 = edit("pick", "return 1");
  auto v2 = edit("pick", "return 2");
  // By commit, full or abbreviated.
  SkillVersion at1 = show("pick@" + v1.commit);
  EXPECT_EQ(at1.source, skill_source("pick", "return 1"));
  EXPECT_EQ(at1.version, 1);
  EXPECT_EQ(at1.commit, v1.commit);
  EXPECT_EQ(show("pick@" + v1.commit.substr(0, 10)).commit, v1.commit);
  EXPECT_EQ(show("pick@HEAD~1").commit, v1.commit);
  // By branch.
  must(create_branch(repo(), "old", v1.commit));
  SkillVersion on_old = show("pick@old");
  EXPECT_EQ(on_old.commit, v1.commit);
  EXPECT_EQ(on_old.source, skill_source("pick", "return 1"));
  SkillVersion on_main = show("pick@main");
  EXPECT_EQ(on_main.commit, v2.commit);
  EXPECT_EQ(on_main.version, 2);
  EXPECT_EQ(on_main.version_count, 2);
  // Default: the tip.
  EXPECT_EQ(show("pick").commit, head());
  // Errors.
  EXPECT_TRUE(fails_with(resolve_skill(repo(), {"pick", "nosuchrev"}), ErrorKind::not_found, "unknown revision 'nosuchrev'"));
  EXPECT_TRUE(fails_with(resolve_skill(repo(), {"nosuch", ""}), ErrorKind::not_found, "no skill named 'nosuch'"));
  std::string init_commit = parents_of(parents_of(parents_of(v2.commit)[0])[0])[0];
  EXPECT_TRUE(fails_with(resolve_skill(repo(), {"pick", init_commit}), ErrorKind::not_found, "did not exist at"));
}

TEST_F(SkillsTest, ResolveASkillThatExistsOnlyOnAnotherBranch) {
  propose("pick");
  must(create_branch(repo(), "feature", ""));
  must(switch_branch(repo(), "feature", false));
  propose("place");
  auto on_feature = edit("place", "return 'f'");
  must(move_skill(repo(), "pick", "grab", ""));
  must(switch_branch(repo(), "main", false));
  SkillVersion place = show("place@feature");
  EXPECT_EQ(place.name, "place");
  EXPECT_EQ(place.source, skill_source("place", "return 'f'"));
  EXPECT_EQ(place.commit, ref("refs/heads/feature"));
  EXPECT_EQ(show("place@" + on_feature.commit).source, skill_source("place", "return 'f'"));
  EXPECT_EQ(show("grab@feature").id, show("pick").id) << "renamed on the other branch";
  // Without a revision, the current branch decides.
  EXPECT_TRUE(fails_with(resolve_skill(repo(), {"place", ""}), ErrorKind::not_found, "no skill named 'place'"));
  EXPECT_TRUE(fails_with(resolve_skill(repo(), {"nosuch", "feature"}), ErrorKind::not_found, "no skill named 'nosuch'"));
}

TEST_F(SkillsTest, ResolveReportsCallsAndCallers) {
  propose("pick");
  propose("place");
  propose("stack");
  must(edit_skill(repo(), "stack", skill_source("stack", "pick(a); place(b); helper(c); obj.pick(d)"), "", std::nullopt));
  SkillVersion stack = show("stack");
  EXPECT_EQ(stack.calls, (std::vector<std::string>{"pick", "place"}));
  EXPECT_EQ(show("pick").callers, std::vector<std::string>{"stack"});
  EXPECT_TRUE(show("stack").callers.empty());
}

TEST_F(SkillsTest, ListSkills) {
  propose("pick", "Picks.");
  propose("place", "Places.");
  edit("place", "pick(x)");
  auto list = must(list_skills(repo()));
  ASSERT_EQ(list.size(), 2u);
  EXPECT_EQ(list[0].name, "pick");
  EXPECT_EQ(list[0].status, "proposed");
  EXPECT_EQ(list[0].versions, 0);
  EXPECT_EQ(list[1].name, "place");
  EXPECT_EQ(list[1].status, "implemented");
  EXPECT_EQ(list[1].versions, 1);
  EXPECT_EQ(list[1].calls, std::vector<std::string>{"pick"});
}

// ---- pure functions -------------------------------------------------------------------------------

TEST(ParseSkillRef, Forms) {
  auto r = must(parse_skill_ref("move_block@3"));
  EXPECT_EQ(r.name, "move_block");
  EXPECT_EQ(r.rev, "3");
  r = must(parse_skill_ref("move_block"));
  EXPECT_EQ(r.rev, "");
  r = must(parse_skill_ref("move_block@feature/x"));
  EXPECT_EQ(r.rev, "feature/x");
  EXPECT_TRUE(fails_with(parse_skill_ref("move_block@"), ErrorKind::invalid, "empty revision in 'move_block@'"));
  EXPECT_TRUE(fails_with(parse_skill_ref("move-block@2"), ErrorKind::invalid, "invalid skill name 'move-block'"));
  EXPECT_TRUE(fails_with(parse_skill_ref("@2"), ErrorKind::invalid, "must not be empty"));
}

TEST(CheckSkillSource, ReturnsTheDocstringsFirstLine) {
  EXPECT_EQ(must(check_skill_source("f", "def f(a, b):\n    \"\"\"Moves a block.\n\n    More.\n    \"\"\"\n", true)),
            "Moves a block.");
  EXPECT_EQ(must(check_skill_source("f", "def f():\n    '''Single quotes.'''\n    pass\n", true)), "Single quotes.");
  EXPECT_EQ(must(check_skill_source("f", "def f():\n    r\"\"\"Raw.\"\"\"\n", true)), "Raw.");
  EXPECT_EQ(must(check_skill_source("f", "def f():\n    \"\"\"\n    On the next line.\n    \"\"\"\n", true)),
            "On the next line.");
  // Annotations, defaults and a signature over several lines.
  EXPECT_EQ(must(check_skill_source("f",
                                    "import numpy as np\n\n"
                                    "def f(a: int,\n      b: dict = {'k': (1, 2)}) -> list[int]:\n"
                                    "    \"\"\"Doc.\"\"\"\n",
                                    true)),
            "Doc.");
  EXPECT_EQ(must(check_skill_source("f", "def f ():\n    pass\n", false)), "");
}

TEST(CheckSkillSource, Rejections) {
  EXPECT_TRUE(fails_with(check_skill_source("f", "def g():\n    pass\n", false), ErrorKind::invalid, "no top-level 'def f('"));
  EXPECT_TRUE(fails_with(check_skill_source("f", "def ff():\n    pass\n", false), ErrorKind::invalid, "no top-level 'def f('"));
  EXPECT_TRUE(fails_with(check_skill_source("f", "class A:\n    def f(self):\n        pass\n", false), ErrorKind::invalid,
                         "no top-level 'def f('"));
  EXPECT_TRUE(fails_with(check_skill_source("f", "def f(a, b)\n", false), ErrorKind::invalid,
                         "the signature of 'f' does not end with ':'"));
  EXPECT_TRUE(fails_with(check_skill_source("f", "def f():\n    \"\"\"Never closed.\n", true), ErrorKind::invalid,
                         "the docstring of 'f' is not closed"));
  EXPECT_TRUE(fails_with(check_skill_source("f", "def f():\n    return 1\n", true), ErrorKind::invalid,
                         "the header of 'f' has no docstring"));
  EXPECT_TRUE(fails_with(check_skill_source("f", std::string("def f():\n    \"\"\"a\0b\"\"\"\n", 22), false),
                         ErrorKind::invalid, "NUL bytes"));
}

TEST(RenameDef, RenamesOnlyTheTopLevelDef) {
  std::string src =
      "def pick(obj):\n"
      "    \"\"\"pick up obj; see pick_up.\"\"\"\n"
      "    def pick_inner():\n"
      "        pass\n"
      "    return pick_up(obj)\n";
  EXPECT_EQ(rename_def(src, "pick", "grab"),
            "def grab(obj):\n"
            "    \"\"\"pick up obj; see pick_up.\"\"\"\n"
            "    def pick_inner():\n"
            "        pass\n"
            "    return pick_up(obj)\n");
  // A longer name with the same prefix is not the def.
  EXPECT_EQ(rename_def("def pick_up(o):\n    pass\ndef pick (o):\n    pass\n", "pick", "grab"),
            "def pick_up(o):\n    pass\ndef grab (o):\n    pass\n");
  EXPECT_EQ(rename_def("def other():\n    pass\n", "pick", "grab"), "def other():\n    pass\n");
}

TEST(CalledNames, FindsCallsOutsideStringsAndComments) {
  std::string src =
      "def stack(blocks):\n"
      "    \"\"\"Calls place(a) in the docstring only.\"\"\"\n"
      "    # pick(x) in a comment\n"
      "    s = 'say(\"hi\")' + \"move(1)\" + '''\n"
      "    triple(1)\n"
      "    '''\n"
      "    for b in blocks:\n"
      "        put_first_on_second (get_object_pose(b), target)\n"
      "        np.array([1, 2])\n"
      "        obj.pick(b)\n"
      "        obj . place (b)\n"
      "        escaped = 'it\\'s fake(1)'\n"
      "    def helper(x):\n"
      "        return move_block_next_to(x, y)\n"
      "    return helper(blocks)\n";
  EXPECT_EQ(called_names(src), (std::vector<std::string>{"get_object_pose", "helper", "move_block_next_to",
                                                          "put_first_on_second"}));
}

TEST(CalledNames, DefNamesAreNotCalls) {
  EXPECT_TRUE(called_names("def pick(obj):\n    pass\n").empty());
  EXPECT_EQ(called_names("def a(x):\n    return b(x)\n"), std::vector<std::string>{"b"});
  EXPECT_TRUE(called_names("").empty());
  EXPECT_TRUE(called_names("x = 'unterminated(").empty());
}

TEST(ReferencedNames, SkillsUsedAsValuesAndInFStringsCount) {
  std::string src =
      "def line_up(objs, place=place_next_to):\n"
      "    step = stack_on\n"
      "    for a, b in zip(objs, objs[1:]):\n"
      "        step(b, a, gap=gap_mm)\n"
      "    list(map(lift, objs))\n"
      "    say(f'{describe(objs[0])} done, {count!r}')\n"
      "    say('not_a_dep(1) ' + \"{hidden}\")\n"
      "    obj.attr_only\n"
      "    # commented_out\n";
  auto names = referenced_names(src);
  auto has = [&](const char* n) { return std::find(names.begin(), names.end(), n) != names.end(); };
  for (const char* n : {"place_next_to", "stack_on", "step", "zip", "lift", "describe", "count", "say", "gap_mm"})
    EXPECT_TRUE(has(n)) << n;
  for (const char* n : {"line_up", "gap", "place", "not_a_dep", "hidden", "attr_only", "commented_out"})
    EXPECT_FALSE(has(n)) << n;
  // Calls only, for comparison: the value uses are what called_names misses.
  auto calls = called_names(src);
  EXPECT_EQ(std::count(calls.begin(), calls.end(), "stack_on"), 0);
  EXPECT_EQ(std::count(calls.begin(), calls.end(), "describe"), 0);
  EXPECT_TRUE(called_names("class Foo(Base):\n    pass\n").empty());  // a class is not a call
}

}  // namespace
}  // namespace skl::engine
