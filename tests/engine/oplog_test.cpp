#include "engine/oplog.h"

#include <gtest/gtest.h>

#include "engine/merge.h"
#include "tests/engine/fixture.h"

namespace skl::engine {
namespace {

using skl::testing::fails_with;
using skl::testing::must;
using skl::testing::read_file;
using skl::testing::skill_source;

class OpLogTest : public skl::testing::RepoTest {
 protected:
  std::string source_now(const std::string& name) { return file_at(format::skill_source_path(name)).value_or("<none>"); }
};

TEST_F(OpLogTest, EveryOperationIsRecordedNewestFirst) {
  propose("pick");
  edit("pick", "return 1");
  auto ops = must(op_log(repo(), 0));
  ASSERT_EQ(ops.size(), 3u);
  EXPECT_EQ(ops[0].kind, "edit");
  EXPECT_EQ(ops[0].description, "edit pick");
  EXPECT_EQ(ops[1].kind, "propose");
  EXPECT_EQ(ops[2].kind, "init");
  EXPECT_EQ(ops[0].command, "skl-unit-tests");
  EXPECT_EQ(ops[0].user, "Test User <test@example.com>");
  ASSERT_EQ(ops[0].changes.size(), 1u);
  EXPECT_EQ(ops[0].changes[0].ref, "refs/heads/main");
  EXPECT_EQ(ops[0].changes[0].after, head());
  EXPECT_EQ(ops[0].changes[0].before, parents_of(head())[0]);
  EXPECT_EQ(ops[2].changes[0].before, "") << "init created main";
  EXPECT_EQ(ops[0].head_after, "refs/heads/main");
  EXPECT_EQ(must(op_log(repo(), 2)).size(), 2u);
  // A refused operation moves nothing and records nothing.
  ASSERT_FALSE(edit_skill(repo(), "nosuch", skill_source("nosuch"), "", std::nullopt));
  EXPECT_EQ(must(op_log(repo(), 0)).size(), 3u);
}

TEST_F(OpLogTest, UndoTwiceGoesTwoStepsBackAndRedoReapplies) {
  propose("pick");
  auto v1 = edit("pick", "return 1");
  auto v2 = edit("pick", "return 2");

  auto u1 = must(undo(repo()));
  EXPECT_EQ(u1.undone.kind, "edit");
  EXPECT_EQ(head(), v1.commit);
  ASSERT_EQ(u1.changes.size(), 1u);
  EXPECT_EQ(u1.changes[0].ref, "refs/heads/main");
  EXPECT_EQ(u1.changes[0].before, v2.commit);
  EXPECT_EQ(u1.changes[0].after, v1.commit);
  EXPECT_EQ(read_file(dir() + "/skills/pick.py"), skill_source("pick", "return 1")) << "working tree follows";

  std::string first_edit_op = must(op_log(repo(), 0))[2].id;  // undo, edit 2, edit 1, …
  auto u2 = must(undo(repo()));
  EXPECT_EQ(u2.undone.id, first_edit_op) << "the second undo reverses the operation before";
  std::string propose_commit = parents_of(v1.commit)[0];
  EXPECT_EQ(head(), propose_commit);
  EXPECT_EQ(source_now("pick"), skill_source("pick", "..."));

  auto r1 = must(redo(repo()));
  EXPECT_EQ(r1.undone.id, u2.undone.id) << "redo re-applies the most recently undone";
  EXPECT_EQ(head(), v1.commit);
  auto r2 = must(redo(repo()));
  EXPECT_EQ(r2.undone.id, u1.undone.id);
  EXPECT_EQ(head(), v2.commit);
  EXPECT_EQ(read_file(dir() + "/skills/pick.py"), skill_source("pick", "return 2"));
  EXPECT_TRUE(fails_with(redo(repo()), ErrorKind::invalid, "nothing to redo"));

  // Undo after redo undoes the re-applied operation again.
  must(undo(repo()));
  EXPECT_EQ(head(), v1.commit);

  auto ops = must(op_log(repo(), 0));
  EXPECT_EQ(ops[0].kind, "undo");
  EXPECT_EQ(ops[0].target, u1.undone.id);
  EXPECT_EQ(ops[0].description, "undo edit pick");
}

TEST_F(OpLogTest, ANewOperationClearsRedo) {
  propose("pick");
  edit("pick", "return 1");
  must(undo(repo()));
  edit("pick", "return 'other'");
  EXPECT_TRUE(fails_with(redo(repo()), ErrorKind::invalid, "nothing to redo"));
  // Undo still walks back through the new operation first, then the propose.
  must(undo(repo()));
  EXPECT_EQ(source_now("pick"), skill_source("pick", "..."));
  must(undo(repo()));
  EXPECT_FALSE(file_at("skills/pick.py"));
}

TEST_F(OpLogTest, UndoOfTheFirstOperationIsRefused) {
  std::string init_head = head();
  EXPECT_TRUE(fails_with(undo(repo()), ErrorKind::invalid, "nothing to undo"));
  propose("pick");
  must(undo(repo()));
  EXPECT_EQ(head(), init_head);
  EXPECT_TRUE(fails_with(undo(repo()), ErrorKind::invalid, "nothing to undo"));
  EXPECT_EQ(head(), init_head);
  EXPECT_EQ(ref("refs/heads/main"), init_head);
}

TEST_F(OpLogTest, UndoBranchAndSwitch) {
  propose("pick");
  must(create_branch(repo(), "feature", ""));
  must(switch_branch(repo(), "feature", false));
  EXPECT_EQ(must(repo().current_branch()), "feature");
  must(undo(repo()));
  EXPECT_EQ(must(repo().current_branch()), "main") << "undo of a switch moves HEAD back";
  EXPECT_NE(ref("refs/heads/feature"), "");
  must(undo(repo()));
  EXPECT_EQ(ref("refs/heads/feature"), "") << "undo of branch creation deletes it";
  must(redo(repo()));
  EXPECT_EQ(ref("refs/heads/feature"), head());
}

TEST_F(OpLogTest, UndoRefusesWhenTheRefMovedSince) {
  propose("pick");
  auto v1 = edit("pick", "return 1");
  must(undo(repo()));
  // main moves outside skl's op log (a plain git commit): redo would overwrite it.
  skl::testing::write_file(dir() + "/skills/pick.py", skill_source("pick", "return 'git'"));
  auto g = git("commit -q -a -m 'by hand'");
  ASSERT_EQ(g.exit_code, 0) << g.output;
  std::string by_hand = head();
  // Redo would overwrite the plain-git commit: refused (the reconciled commit is a new operation,
  // which clears redo; or, read before reconciling, main has moved since).
  auto r = redo(repo());
  ASSERT_FALSE(r) << "redo overwrote a plain-git commit";
  EXPECT_TRUE(fails_with(r, ErrorKind::invalid, "nothing to redo") ||
              fails_with(r, ErrorKind::conflict, "refs/heads/main has moved since"))
      << r.error().message;
  EXPECT_EQ(head(), by_hand);
  // The plain-git commit is reconciled into the log as an operation of its own.
  auto ops = must(op_log(repo(), 0));
  EXPECT_EQ(ops[0].kind, "reconcile");
  // Undo reverses the reconciled plain-git commit.
  must(undo(repo()));
  EXPECT_EQ(head(), parents_of(v1.commit)[0]);
}

}  // namespace
}  // namespace skl::engine
