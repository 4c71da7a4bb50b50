#include "engine/index.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <functional>

#include "engine/fsck.h"
#include "engine/history.h"
#include "engine/merge.h"
#include "engine/oplog.h"
#include "tests/engine/fixture.h"

namespace skl::engine {
namespace {

using skl::testing::must;
using skl::testing::skill_source;

// The first line where two dumps differ, with its table, for a readable failure.
std::string first_difference(const std::string& a, const std::string& b) {
  size_t pa = 0, pb = 0;
  std::string table;
  while (pa < a.size() || pb < b.size()) {
    size_t ea = a.find('\n', pa), eb = b.find('\n', pb);
    std::string la = pa < a.size() ? a.substr(pa, ea - pa) : "<end>";
    std::string lb = pb < b.size() ? b.substr(pb, eb - pb) : "<end>";
    if (la.rfind("## ", 0) == 0) table = la;
    if (la != lb) return table + "\n  incremental: " + la + "\n  rebuilt:     " + lb;
    pa = ea == std::string::npos ? a.size() : ea + 1;
    pb = eb == std::string::npos ? b.size() : eb + 1;
  }
  return "none";
}

class IndexTest : public skl::testing::RepoTest {
 protected:
  Index& index() { return impl().updated_index(); }
  std::string main_ref() { return "refs/heads/main"; }
  std::string id_of(const std::string& name) { return must(resolve_skill(repo(), {name, ""})).id; }
  std::vector<std::string> subjects(const std::vector<LogRow>& rows) {
    std::vector<std::string> out;
    for (const auto& r : rows) out.push_back(r.subject);
    return out;
  }
};

// Issue 2: "A test proves that a rebuilt index equals the incrementally maintained one."
TEST_F(IndexTest, RebuiltEqualsIncrementalAfterMixedOperations) {
  auto sw = [&](const std::string& b) { must(switch_branch(repo(), b, false), "switch"); };
  auto ed = [&](const std::string& n, const std::string& body) { edit(n, body); };
  auto merge_clean = [&](const std::string& rev) {
    auto r = must(merge(repo(), rev, ""), "merge");
    if (r.outcome == MergeResult::Outcome::conflicts) throw std::runtime_error("unexpected conflict merging " + rev);
  };
  std::vector<std::pair<std::string, std::function<void()>>> steps = {
      {"propose a", [&] { propose("a"); }},
      {"propose b", [&] { propose("b"); }},
      {"propose c", [&] { propose("c"); }},
      {"edit a", [&] { ed("a", "return 1"); }},
      {"edit b calls a", [&] { ed("b", "return a(1)"); }},
      {"edit c", [&] { ed("c", "return 'c1'"); }},
      {"edit a again", [&] { ed("a", "return 2"); }},
      {"mv c c2", [&] { must(move_skill(repo(), "c", "c2", "")); }},
      {"edit c2", [&] { ed("c2", "return 'c2'"); }},
      {"rm b", [&] { must(remove_skill(repo(), "b", "")); }},
      {"revert b (restore)", [&] { must(revert_skill(repo(), {"b", ""}, "")); }},
      {"branch feature", [&] { must(create_branch(repo(), "feature", "")); }},
      {"switch feature", [&] { sw("feature"); }},
      {"edit a on feature", [&] { ed("a", "return 3"); }},
      {"propose d on feature", [&] { propose("d"); }},
      {"edit d calls c2", [&] { ed("d", "return c2(a(0))"); }},
      {"switch main", [&] { sw("main"); }},
      {"edit c2 on main", [&] { ed("c2", "return 'c3'"); }},
      {"merge feature", [&] { merge_clean("feature"); }},
      {"undo merge", [&] { must(undo(repo())); }},
      {"redo merge", [&] { must(redo(repo())); }},
      {"edit a after merge", [&] { ed("a", "return 4"); }},
      {"undo edit", [&] { must(undo(repo())); }},
      {"undo redo", [&] { must(undo(repo())); }},
      {"redo", [&] { must(redo(repo())); }},
      {"plain git commit",
       [&] {
         skl::testing::write_file(dir() + "/skills/b.py", skill_source("b", "return a(2)"));
         auto g = git("commit -q -a -m 'hand edit'");
         if (g.exit_code != 0) throw std::runtime_error(g.output);
       }},
      {"edit b after plain git", [&] { ed("b", "return a(3)"); }},
      {"branch topic", [&] { must(create_branch(repo(), "topic", "")); }},
      {"switch topic", [&] { sw("topic"); }},
      {"mv a a2 on topic", [&] { must(move_skill(repo(), "a", "a2", "")); }},
      {"edit a2 on topic", [&] { ed("a2", "return 5"); }},
      {"switch main again", [&] { sw("main"); }},
      {"edit c2 on main again", [&] { ed("c2", "return 'c4'"); }},
      {"reopen", [&] { reopen(); }},
      {"merge topic", [&] { merge_clean("topic"); }},
      {"revert a2@1", [&] { must(revert_skill(repo(), {"a2", "1"}, "")); }},
      {"rm d", [&] { must(remove_skill(repo(), "d", "")); }},
      {"undo rm", [&] { must(undo(repo())); }},
      {"delete branch topic", [&] { must(delete_branch(repo(), "topic", false), "delete branch"); }},
      {"undo delete", [&] { must(undo(repo())); }},
      {"switch feature again", [&] { sw("feature"); }},
      {"edit d on feature", [&] { ed("d", "return 'feature d'"); }},
      {"switch main 3", [&] { sw("main"); }},
      {"merge feature again", [&] { merge_clean("feature"); }},
      {"edit c2 once more", [&] { ed("c2", "return 'c5'"); }},
      {"revert c2", [&] { must(revert_skill(repo(), {"c2", ""}, "")); }},
      {"mv b b_renamed", [&] { must(move_skill(repo(), "b", "b_renamed", "")); }},
      {"undo mv", [&] { must(undo(repo())); }},
      {"propose e", [&] { propose("e"); }},
      {"edit e", [&] { ed("e", "return b(1)"); }},
      {"undo e edit", [&] { must(undo(repo())); }},
      {"undo e propose", [&] { must(undo(repo())); }},
      {"redo e propose", [&] { must(redo(repo())); }},
      {"branch x", [&] { must(create_branch(repo(), "x", "")); }},
      {"edit a2 on main", [&] { ed("a2", "return 'main'"); }},
      {"switch x", [&] { sw("x"); }},
      {"edit a2 on x", [&] { ed("a2", "return 'x'"); }},
      {"switch main 4", [&] { sw("main"); }},
      {"conflicting merge x",
       [&] {
         auto r = must(merge(repo(), "x", ""));
         if (r.outcome != MergeResult::Outcome::conflicts) throw std::runtime_error("expected a conflict");
         must(edit_skill(repo(), "a2", skill_source("a2", "return 'both'"), "", std::nullopt));
         must(merge_continue(repo(), "resolved"));
       }},
  };
  ASSERT_GE(steps.size(), 50u);
  for (const auto& [label, fn] : steps) {
    SCOPED_TRACE("after step '" + label + "'");
    ASSERT_NO_THROW(fn());
    std::string incremental = incremental_dump();
    std::string rebuilt = rebuilt_dump();
    ASSERT_EQ(incremental, rebuilt) << "first difference: " << first_difference(incremental, rebuilt);
  }
  // fsck agrees, and the engine's own rebuild gives the same content.
  std::string before = incremental_dump();
  auto rep = must(fsck(repo()));
  EXPECT_FALSE(rep.index_rebuilt);
  EXPECT_TRUE(rep.problems.empty()) << rep.problems.front();
  must(rebuild_index(repo()));
  EXPECT_EQ(must(dump_index(repo())), before);
}

// The smallest case of the test above: a commit no ref reaches any more (undone) is not part of
// the projection (FORMAT.md: "one row per commit reachable from branches …").
TEST_F(IndexTest, UndoneCommitLeavesTheIndex) {
  propose("a");
  std::string undone = edit("a", "return 1").commit;
  must(undo(repo()));
  std::string incremental = incremental_dump();
  EXPECT_EQ(incremental.find(undone), std::string::npos) << "the undone commit is still indexed";
  EXPECT_EQ(incremental, rebuilt_dump()) << "first difference: " << first_difference(incremental, rebuilt_dump());
  // Redo brings it back.
  must(redo(repo()));
  EXPECT_NE(incremental_dump().find(undone), std::string::npos);
  EXPECT_EQ(incremental_dump(), rebuilt_dump());
}

TEST_F(IndexTest, DeletedBranchLeavesTheIndex) {
  propose("a");
  must(create_branch(repo(), "feature", ""));
  must(switch_branch(repo(), "feature", false));
  std::string only_there = edit("a", "return 'f'").commit;
  must(switch_branch(repo(), "main", false));
  ASSERT_TRUE(delete_branch(repo(), "feature", /*force=*/true));
  std::string incremental = incremental_dump();
  EXPECT_EQ(incremental.find(only_there), std::string::npos) << "a commit of the deleted branch is still indexed";
  EXPECT_EQ(incremental, rebuilt_dump()) << "first difference: " << first_difference(incremental, rebuilt_dump());
}

TEST_F(IndexTest, DumpIsNotEmptyAndRecordsItsTip) {
  propose("a");
  edit("a", "return 1");
  std::string d = incremental_dump();
  for (const char* table : {"## commits", "## touches", "## refs", "## reach", "## skills", "## deps", "## tasks"})
    EXPECT_NE(d.find(table), std::string::npos) << table;
  EXPECT_NE(d.find(head()), std::string::npos);
  EXPECT_EQ(index().built_from(main_ref()), head());
  EXPECT_EQ(index().commit_count(), 3);
}

TEST_F(IndexTest, CatchesUpWithCommitsMadeByAnotherProcess) {
  propose("a");
  std::string before = incremental_dump();
  // Another "process": a second Repo on the same directory writes an edit.
  {
    auto other = must(Repo::open(dir(), skl::testing::test_context()));
    must(edit_skill(other, "a", skill_source("a", "return 'other'"), "", std::nullopt));
  }
  EXPECT_EQ(index().built_from(main_ref()), head());
  std::string after = incremental_dump();
  EXPECT_NE(after, before);
  EXPECT_EQ(after, rebuilt_dump());
}

TEST_F(IndexTest, RebuildsItselfAfterGarbageBytes) {
  propose("a");
  edit("a", "return 1");
  edit("a", "return 2");
  std::string good = incremental_dump();
  std::string path = index().path();
  m_repo.reset();  // no open connection while the file is damaged
  std::string garbage;
  for (int i = 0; i < 4096; ++i) garbage.push_back(static_cast<char>((i * 37 + 11) & 0xff));
  skl::testing::write_file(path, garbage);
  std::error_code ec;
  std::filesystem::remove(path + "-wal", ec);
  std::filesystem::remove(path + "-shm", ec);

  reopen();
  auto log_result = must(log(repo(), LogRequest{}));
  EXPECT_EQ(log_result.rows.size(), 4u);
  EXPECT_EQ(log_result.rows[0].oid, head());
  auto warnings = repo().take_warnings();
  ASSERT_EQ(warnings.size(), 1u);
  EXPECT_NE(warnings[0].message.find("the index was unreadable"), std::string::npos) << warnings[0].message;
  EXPECT_NE(warnings[0].message.find("rebuilt from history"), std::string::npos) << warnings[0].message;
  EXPECT_EQ(incremental_dump(), good);
  // And it keeps working incrementally afterwards.
  edit("a", "return 3");
  EXPECT_EQ(incremental_dump(), rebuilt_dump());
}

TEST_F(IndexTest, RebuildsAfterGarbageWithASqliteHeader) {
  propose("a");
  std::string good = incremental_dump();
  std::string path = index().path();
  m_repo.reset();
  std::string bytes = skl::testing::read_file(path);
  ASSERT_GT(bytes.size(), 200u);
  for (size_t i = 100; i < bytes.size(); ++i) bytes[i] = static_cast<char>(0xA5 ^ (i & 0xff));
  skl::testing::write_file(path, bytes);
  reopen();
  EXPECT_EQ(must(log(repo(), LogRequest{})).rows.size(), 2u);
  EXPECT_EQ(incremental_dump(), good);
}

TEST_F(IndexTest, DeletingTheIndexLosesNothing) {
  propose("a");
  edit("a", "return 1");
  must(move_skill(repo(), "a", "b", ""));
  std::string good = incremental_dump();
  std::string path = index().path();
  m_repo.reset();
  for (const char* suffix : {"", "-wal", "-shm"}) std::filesystem::remove(path + suffix);
  reopen();
  EXPECT_EQ(must(log(repo(), LogRequest{})).rows.size(), 4u);
  EXPECT_EQ(incremental_dump(), good);
}

TEST_F(IndexTest, VersionsAndIdsAcrossRenames) {
  propose("pick");
  auto v1 = edit("pick", "return 1");
  must(move_skill(repo(), "pick", "grab", ""));
  auto v2 = edit("grab", "return 2");
  std::string id = id_of("grab");

  auto versions = index().versions(main_ref(), id);
  ASSERT_EQ(versions.size(), 2u);
  EXPECT_EQ(versions[0].number, 1);
  EXPECT_EQ(versions[0].oid, v1.commit);
  EXPECT_EQ(versions[0].name, "pick");
  EXPECT_EQ(versions[0].event, "edit");
  EXPECT_EQ(versions[1].number, 2);
  EXPECT_EQ(versions[1].oid, v2.commit);
  EXPECT_EQ(versions[1].name, "grab");
  EXPECT_EQ(versions[1].subject, "edit grab: new revision by hand");

  EXPECT_EQ(index().skill_id_for_name(main_ref(), "grab"), id);
  EXPECT_EQ(index().skill_id_for_name(main_ref(), "pick"), id) << "the old name still finds the skill";
  EXPECT_EQ(index().skill_id_for_name(main_ref(), "nosuch"), std::nullopt);

  // A new skill takes the old name: the name now means the new skill.
  propose("pick");
  std::string new_id = id_of("pick");
  EXPECT_NE(new_id, id);
  EXPECT_EQ(index().skill_id_for_name(main_ref(), "pick"), new_id);
  EXPECT_TRUE(index().versions(main_ref(), new_id).empty());
  // Removed: still found through history.
  must(remove_skill(repo(), "grab", ""));
  EXPECT_EQ(index().skill_id_for_name(main_ref(), "grab"), id);
  EXPECT_EQ(index().versions(main_ref(), id).size(), 2u);
  // Other branches are not mixed in.
  EXPECT_EQ(index().skill_id_for_name("refs/heads/nosuch", "grab"), std::nullopt);
}

TEST_F(IndexTest, SkillsAndDependencies) {
  propose("a");
  propose("b");
  propose("c");
  edit("b", "return a(1) + c.x(2)");
  edit("c", "# b(1)\n    return 'b(2)'");
  auto skills = index().skills(main_ref());
  ASSERT_EQ(skills.size(), 3u);
  EXPECT_EQ(skills[0].name, "a");
  EXPECT_EQ(skills[1].name, "b");
  EXPECT_EQ(skills[1].calls, std::vector<std::string>{"a"});
  EXPECT_EQ(skills[1].status, "implemented");
  EXPECT_TRUE(skills[2].calls.empty());
  EXPECT_EQ(index().callers(main_ref(), id_of("a")), std::vector<std::string>{id_of("b")});
  EXPECT_TRUE(index().callers(main_ref(), id_of("b")).empty());
}

TEST_F(IndexTest, LogFiltersBySkillAndEvent) {
  propose("a");
  propose("b");
  edit("a", "return 1", "first a");
  edit("b", "return 1", "first b");
  must(move_skill(repo(), "a", "a2", ""));
  edit("a2", "return 2", "second a");
  must(remove_skill(repo(), "b", ""));

  LogQuery all{main_ref(), "", "", 0, true};
  auto rows = index().log(all);
  EXPECT_EQ(subjects(rows), (std::vector<std::string>{"rm b", "edit a2: second a", "mv a a2", "edit b: first b",
                                                       "edit a: first a", "propose b: propose b", "propose a: propose a",
                                                       "init skill repository"}));
  EXPECT_EQ(rows[1].event, "edit");
  EXPECT_EQ(rows[1].skills, std::vector<std::string>{"a2"});
  EXPECT_EQ(rows[1].author, "Test User");
  EXPECT_EQ(rows[1].email, "test@example.com");
  EXPECT_EQ(rows[1].body, "second a");
  EXPECT_NE(rows[1].trailers.find("Skl-Event: edit\n"), std::string::npos) << rows[1].trailers;
  EXPECT_EQ(rows[1].parents, std::vector<std::string>{rows[2].oid});
  EXPECT_TRUE(rows.back().parents.empty());

  LogQuery by_a{main_ref(), id_of("a2"), "", 0, true};
  EXPECT_EQ(subjects(index().log(by_a)),
            (std::vector<std::string>{"edit a2: second a", "mv a a2", "edit a: first a", "propose a: propose a"}));
  LogQuery edits{main_ref(), "", "edit", 0, true};
  EXPECT_EQ(subjects(index().log(edits)), (std::vector<std::string>{"edit a2: second a", "edit b: first b", "edit a: first a"}));
  LogQuery a_edits{main_ref(), id_of("a2"), "edit", 0, true};
  EXPECT_EQ(subjects(index().log(a_edits)), (std::vector<std::string>{"edit a2: second a", "edit a: first a"}));
  LogQuery limited{main_ref(), "", "", 2, false};
  auto two = index().log(limited);
  EXPECT_EQ(subjects(two), (std::vector<std::string>{"rm b", "edit a2: second a"}));
  EXPECT_EQ(two[1].body, "") << "no bodies when not asked for";

  // Through the engine: by name, including a removed skill and an old name.
  LogRequest req;
  req.skill = "b";
  EXPECT_EQ(subjects(must(log(repo(), req)).rows), (std::vector<std::string>{"rm b", "edit b: first b", "propose b: propose b"}));
  req.skill = "a";
  req.event = "mv";
  EXPECT_EQ(subjects(must(log(repo(), req)).rows), std::vector<std::string>{"mv a a2"});
  req = {};
  req.event = "bogus";
  EXPECT_FALSE(log(repo(), req));
}

TEST_F(IndexTest, LogOfAnotherBranch) {
  propose("a");
  must(create_branch(repo(), "feature", ""));
  must(switch_branch(repo(), "feature", false));
  edit("a", "return 'f'", "on feature");
  must(switch_branch(repo(), "main", false));
  LogQuery q{"refs/heads/feature", "", "", 0, false};
  EXPECT_EQ(index().log(q).size(), 3u);
  q.ref = main_ref();
  EXPECT_EQ(index().log(q).size(), 2u);
}

}  // namespace
}  // namespace skl::engine
