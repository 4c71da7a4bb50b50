#include "engine/merge.h"

#include <gtest/gtest.h>

#include <filesystem>

#include "engine/oplog.h"
#include "tests/engine/fixture.h"

namespace skl::engine {
namespace {

using skl::testing::fails_with;
using skl::testing::must;
using skl::testing::read_file;
using skl::testing::skill_source;

class MergeTest : public skl::testing::RepoTest {
 protected:
  // main has skills a and b; branch feature starts there.
  void SetUp() override {
    RepoTest::SetUp();
    propose("a");
    propose("b");
    edit("a", "return 'a0'");
    edit("b", "return 'b0'");
    m_base = head();
    must(create_branch(repo(), "feature", ""));
  }
  void on(const std::string& branch) { must(switch_branch(repo(), branch, false), "switch"); }
  size_t op_count() { return must(op_log(repo(), 0)).size(); }

  std::string m_base;
};

TEST_F(MergeTest, Branches) {
  auto list = must(list_branches(repo()));
  ASSERT_EQ(list.size(), 2u);
  EXPECT_EQ(list[0].name, "feature");
  EXPECT_FALSE(list[0].current);
  EXPECT_EQ(list[1].name, "main");
  EXPECT_TRUE(list[1].current);
  EXPECT_EQ(list[0].commit, m_base);
  EXPECT_TRUE(fails_with(create_branch(repo(), "feature", ""), ErrorKind::invalid, "a branch named 'feature' already exists"));
  EXPECT_TRUE(fails_with(create_branch(repo(), "bad..name", ""), ErrorKind::invalid, "'bad..name' is not a valid branch name"));
  EXPECT_TRUE(fails_with(switch_branch(repo(), "nosuch", false), ErrorKind::not_found, "no branch named 'nosuch'"));
  EXPECT_TRUE(fails_with(switch_branch(repo(), "main", false), ErrorKind::invalid, "already on 'main'"));
  on("feature");
  EXPECT_EQ(must(repo().current_branch()), "feature");
}

TEST_F(MergeTest, SwitchBringsTheWorkingTreeAlong) {
  on("feature");
  edit("a", "return 'feature'");
  EXPECT_EQ(read_file(dir() + "/skills/a.py"), skill_source("a", "return 'feature'"));
  on("main");
  EXPECT_EQ(read_file(dir() + "/skills/a.py"), skill_source("a", "return 'a0'"));
}

TEST_F(MergeTest, FastForward) {
  on("feature");
  edit("a", "return 'a1'");
  auto tip = edit("b", "return 'b1'");
  on("main");
  auto r = must(merge(repo(), "feature", ""));
  EXPECT_EQ(r.outcome, MergeResult::Outcome::fast_forward);
  EXPECT_EQ(r.commit, tip.commit);
  EXPECT_EQ(ref("refs/heads/main"), tip.commit);
  EXPECT_EQ(r.changed_skills, (std::vector<std::string>{"a", "b"}));
  EXPECT_EQ(read_file(dir() + "/skills/b.py"), skill_source("b", "return 'b1'"));
  // Merging again: nothing to do.
  auto again = must(merge(repo(), "feature", ""));
  EXPECT_EQ(again.outcome, MergeResult::Outcome::up_to_date);
  EXPECT_EQ(ref("refs/heads/main"), tip.commit);
}

TEST_F(MergeTest, CleanMergeOfDifferentSkills) {
  on("feature");
  auto theirs = edit("a", "return 'a-feature'");
  on("main");
  auto ours = edit("b", "return 'b-main'");
  auto r = must(merge(repo(), "feature", "bring in the feature"));
  ASSERT_EQ(r.outcome, MergeResult::Outcome::merged);
  EXPECT_EQ(r.commit, head());
  EXPECT_EQ(r.theirs, theirs.commit);
  EXPECT_EQ(parents_of(r.commit), (std::vector<std::string>{ours.commit, theirs.commit}));
  EXPECT_EQ(*file_at("skills/a.py"), skill_source("a", "return 'a-feature'"));
  EXPECT_EQ(*file_at("skills/b.py"), skill_source("b", "return 'b-main'"));
  EXPECT_EQ(r.changed_skills, std::vector<std::string>{"a"});
  auto msg = format::parse_message(message_of(r.commit));
  EXPECT_EQ(msg.subject, "merge feature into main");
  EXPECT_EQ(msg.body, "bring in the feature");
  EXPECT_EQ(msg.trailer(format::k_trailer_event), "merge");
  EXPECT_EQ(msg.trailers_named(format::k_trailer_skill), std::vector<std::string>{"a"});
  EXPECT_EQ(read_file(dir() + "/skills/a.py"), skill_source("a", "return 'a-feature'"));
  EXPECT_FALSE(merge_state(repo()).in_progress);
}

TEST_F(MergeTest, CleanMergeOfAddedAndRenamedSkills) {
  on("feature");
  propose("c");
  on("main");
  must(move_skill(repo(), "b", "b2", ""));
  auto r = must(merge(repo(), "feature", ""));
  ASSERT_EQ(r.outcome, MergeResult::Outcome::merged);
  EXPECT_TRUE(file_at("skills/c.py"));
  EXPECT_TRUE(file_at("skills/b2.py"));
  EXPECT_FALSE(file_at("skills/b.py"));
}

TEST_F(MergeTest, NoFastForwardMakesAMergeCommit) {
  on("feature");
  auto theirs = edit("a", "return 'a1'");
  on("main");
  auto r = must(merge(repo(), "feature", "", /*no_ff=*/true));
  ASSERT_EQ(r.outcome, MergeResult::Outcome::merged);
  EXPECT_EQ(parents_of(r.commit), (std::vector<std::string>{m_base, theirs.commit}));
}

TEST_F(MergeTest, ConflictChangesNoRefAndListsTheSkill) {
  on("feature");
  auto theirs = edit("a", "return 'theirs'");
  edit("b", "return 'b-theirs'");  // b changes on one side only: no conflict
  on("main");
  auto ours = edit("a", "return 'ours'");
  View before = view();
  size_t ops_before = op_count();

  auto r = must(merge(repo(), "feature", "merge message"));
  ASSERT_EQ(r.outcome, MergeResult::Outcome::conflicts);
  ASSERT_EQ(r.conflicts.size(), 1u);
  EXPECT_EQ(r.conflicts[0].skill, "a");
  EXPECT_EQ(r.conflicts[0].reason, "changed on both sides");
  EXPECT_FALSE(r.conflicts[0].resolved);
  EXPECT_EQ(view(), before) << "every ref and HEAD unchanged";
  EXPECT_EQ(op_count(), ops_before) << "nothing recorded in the op log";
  EXPECT_EQ(head(), ours.commit);
  EXPECT_EQ(read_file(dir() + "/skills/a.py"), skill_source("a", "return 'ours'"));
  EXPECT_EQ(read_file(dir() + "/skills/b.py"), skill_source("b", "return 'b0'"));

  MergeState st = merge_state(repo());
  EXPECT_TRUE(st.in_progress);
  EXPECT_EQ(st.ours, ours.commit);
  ASSERT_EQ(st.conflicts.size(), 1u);
  EXPECT_EQ(st.conflicts[0].skill, "a");

  // The conflict text has both sides.
  std::string text = must(conflict_text(repo(), "a"));
  EXPECT_NE(text.find("<<<<<<< ours"), std::string::npos) << text;
  EXPECT_NE(text.find("return 'ours'"), std::string::npos) << text;
  EXPECT_NE(text.find("return 'theirs'"), std::string::npos) << text;
  EXPECT_NE(text.find(">>>>>>> feature"), std::string::npos) << text;

  // Operations that would move refs under the merge are refused.
  EXPECT_TRUE(fails_with(merge(repo(), "feature", ""), ErrorKind::conflict, "a merge is already in progress"));
  EXPECT_TRUE(fails_with(propose_skill(repo(), "c", skill_source("c"), ""), ErrorKind::conflict, "a merge is in progress"));
  EXPECT_TRUE(fails_with(edit_skill(repo(), "b", skill_source("b", "x"), "", std::nullopt), ErrorKind::conflict,
                         "'b' is not one of its conflicts"));
  EXPECT_TRUE(fails_with(switch_branch(repo(), "feature", false), ErrorKind::conflict, "a merge is in progress"));
  EXPECT_TRUE(fails_with(merge_continue(repo(), ""), ErrorKind::conflict, "unresolved conflicts remain: a"));
  EXPECT_TRUE(fails_with(undo(repo()), ErrorKind::conflict, "a merge is in progress"));
  EXPECT_EQ(view(), before);
}

TEST_F(MergeTest, ResolveWithEditAndContinue) {
  on("feature");
  edit("a", "return 'theirs'");
  auto theirs = edit("b", "return 'b-theirs'");
  on("main");
  auto ours = edit("a", "return 'ours'");
  ASSERT_EQ(must(merge(repo(), "feature", "")).outcome, MergeResult::Outcome::conflicts);

  // A resolution that still has markers is refused.
  std::string marked = must(conflict_text(repo(), "a"));
  EXPECT_TRUE(fails_with(edit_skill(repo(), "a", marked, "", std::nullopt), ErrorKind::invalid, "still has conflict markers"));
  std::string resolution = skill_source("a", "return 'ours and theirs'");
  auto res = must(edit_skill(repo(), "a", resolution, "", std::nullopt));
  EXPECT_EQ(res.commit, "") << "a resolution is not a commit yet";
  EXPECT_EQ(head(), ours.commit);
  ASSERT_EQ(merge_state(repo()).conflicts.size(), 1u);
  EXPECT_TRUE(merge_state(repo()).conflicts[0].resolved);

  auto r = must(merge_continue(repo(), "resolved by hand"));
  ASSERT_EQ(r.outcome, MergeResult::Outcome::merged);
  EXPECT_EQ(head(), r.commit);
  EXPECT_EQ(ref("refs/heads/main"), r.commit);
  EXPECT_EQ(parents_of(r.commit), (std::vector<std::string>{ours.commit, theirs.commit}));
  EXPECT_EQ(*file_at("skills/a.py"), resolution);
  EXPECT_EQ(*file_at("skills/b.py"), skill_source("b", "return 'b-theirs'"));
  EXPECT_EQ(read_file(dir() + "/skills/a.py"), resolution);
  EXPECT_EQ(read_file(dir() + "/skills/b.py"), skill_source("b", "return 'b-theirs'"));
  auto msg = format::parse_message(message_of(r.commit));
  EXPECT_EQ(msg.trailer(format::k_trailer_event), "merge");
  EXPECT_EQ(msg.body, "resolved by hand");
  EXPECT_EQ(msg.trailers_named(format::k_trailer_skill), (std::vector<std::string>{"a", "b"}));
  EXPECT_FALSE(merge_state(repo()).in_progress);
  // The resolution counts as a version of a.
  SkillVersion a = must(resolve_skill(repo(), {"a", ""}));
  EXPECT_EQ(a.event, "merge");
  EXPECT_EQ(a.version_commit, r.commit);
  EXPECT_EQ(a.source, resolution);
}

TEST_F(MergeTest, Abort) {
  on("feature");
  edit("a", "return 'theirs'");
  on("main");
  edit("a", "return 'ours'");
  View before = view();
  ASSERT_EQ(must(merge(repo(), "feature", "")).outcome, MergeResult::Outcome::conflicts);
  must(edit_skill(repo(), "a", skill_source("a", "return 'half done'"), "", std::nullopt));
  Status st = merge_abort(repo());
  ASSERT_TRUE(st) << st.error().message;
  EXPECT_FALSE(merge_state(repo()).in_progress);
  EXPECT_EQ(view(), before);
  EXPECT_EQ(*file_at("skills/a.py"), skill_source("a", "return 'ours'"));
  EXPECT_TRUE(fails_with(merge_abort(repo()), ErrorKind::invalid, "no merge in progress"));
  EXPECT_TRUE(fails_with(merge_continue(repo(), ""), ErrorKind::invalid, "no merge in progress"));
  // Work goes on as before.
  edit("a", "return 'after abort'");
  EXPECT_EQ(*file_at("skills/a.py"), skill_source("a", "return 'after abort'"));
}

TEST_F(MergeTest, RemovedHereChangedThere) {
  on("feature");
  edit("a", "return 'theirs'");
  on("main");
  must(remove_skill(repo(), "a", ""));
  View before = view();
  auto r = must(merge(repo(), "feature", ""));
  ASSERT_EQ(r.outcome, MergeResult::Outcome::conflicts);
  ASSERT_EQ(r.conflicts.size(), 1u);
  EXPECT_EQ(r.conflicts[0].skill, "a");
  EXPECT_EQ(r.conflicts[0].reason, "removed here, changed on feature");
  EXPECT_EQ(view(), before);
}

TEST_F(MergeTest, TwoDifferentSkillsWithTheSameName) {
  // Two people propose a skill of the same name on two branches: two ids, one name.
  on("feature");
  propose("x", "Theirs.");
  std::string theirs_id = must(resolve_skill(repo(), {"x", ""})).id;
  on("main");
  propose("x", "Ours.");
  std::string ours_id = must(resolve_skill(repo(), {"x", ""})).id;
  ASSERT_NE(ours_id, theirs_id);
  View before = view();
  auto r = must(merge(repo(), "feature", ""));
  ASSERT_EQ(r.outcome, MergeResult::Outcome::conflicts);
  ASSERT_EQ(r.conflicts.size(), 1u);
  EXPECT_EQ(r.conflicts[0].skill, "x");
  EXPECT_EQ(r.conflicts[0].reason, "two skills are named 'x'");
  EXPECT_EQ(view(), before);
  // No edit can give two skills one name, so none is taken as a resolution (one skill would be lost).
  EXPECT_TRUE(fails_with(edit_skill(repo(), "x", skill_source("x", "return 'mine'"), "", std::nullopt), ErrorKind::conflict,
                         "two skills are named 'x'"));
  EXPECT_TRUE(fails_with(merge_continue(repo(), ""), ErrorKind::conflict, "unresolved conflicts remain: x"));
  ASSERT_TRUE(merge_abort(repo()));
  EXPECT_EQ(view(), before);
  EXPECT_EQ(must(resolve_skill(repo(), {"x", ""})).id, ours_id);
}

TEST_F(MergeTest, Errors) {
  EXPECT_TRUE(fails_with(merge(repo(), "nosuch", ""), ErrorKind::not_found, "unknown revision 'nosuch'"));
  auto r = must(merge(repo(), "feature", ""));
  EXPECT_EQ(r.outcome, MergeResult::Outcome::up_to_date);
}

}  // namespace
}  // namespace skl::engine
