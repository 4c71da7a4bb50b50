// Hostile trees (entries named `..`, `.git`, symbolic links …) against the tree check and every
// operation that moves a branch or HEAD: each refuses before anything changes.
#include "engine/tree_check.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>

#include "engine/fsck.h"
#include "engine/merge.h"
#include "engine/oplog.h"
#include "tests/engine/hostile_trees.h"

namespace skl::engine {
namespace {

namespace fs = std::filesystem;
using skl::testing::fails_with;
using skl::testing::must;

using skl::testing::Entry;

class TreeCheckTest : public skl::testing::HostileTrees {};

TEST_F(TreeCheckTest, ReportsEveryHostileEntryWithItsPath) {
  git_oid b = blob("x\n");
  git_oid empty = tree({});
  EXPECT_EQ(problem_of(tree({{"100644", "a.py", b}, {"40000", "skills", tree({{"100644", "ok.py", b}})}})), "");
  EXPECT_EQ(problem_of(tree({{"40000", "..", empty}})), "..: '..' leads out of the directory");
  EXPECT_EQ(problem_of(tree({{"40000", ".", empty}})), ".: '.' is the directory itself");
  EXPECT_EQ(problem_of(tree({{"40000", ".git", empty}})), ".git: '.git' is git's own directory");
  EXPECT_EQ(problem_of(tree({{"40000", ".GIT", empty}})), ".GIT: '.GIT' is another spelling of '.git', git's own directory");
  EXPECT_EQ(problem_of(tree({{"100644", ".git.", b}})), ".git.: '.git.' is another spelling of '.git', git's own directory");
  EXPECT_EQ(problem_of(tree({{"40000", "skills", tree({{"40000", "..", empty}})}})), "skills/..: '..' leads out of the directory");
  EXPECT_EQ(problem_of(tree({{"40000", "a", tree({{"40000", "b", tree({{"100644", "git~1", b}})}})}})),
            "a/b/git~1: 'git~1' is another spelling of '.git', git's own directory");
  EXPECT_EQ(problem_of(tree({{"120000", "scenes", blob("/etc")}})),
            "scenes: a symbolic link (mode 120000); skl writes only plain files and directories");
  EXPECT_EQ(problem_of(tree({{"160000", "vendor", b}})), "vendor: a submodule (mode 160000); skl writes only plain files and directories");
  EXPECT_EQ(problem_of(tree({{"100600", "odd", b}})), "odd: an entry of unknown mode 100600");
  EXPECT_EQ(problem_of(tree({{"100644", "bad\xff\x1b[2J", b}})), "bad\\xff\\x1b[2J: a name that is not valid UTF-8");
  EXPECT_EQ(problem_of(tree({{"100644", "a\\b", b}})), "a\\\\b: a name with '\\' in it (a directory separator on Windows)");
  EXPECT_EQ(problem_of(tree({{"100644", "x", b}, {"100644", "x", b}})), "x: a second entry of this name in its directory");
  git_oid missing;
  git_oid_fromstr(&missing, "0123456789012345678901234567890123456789");
  EXPECT_EQ(problem_of(tree({{"100644", "gone.json", missing}})), "gone.json: a file whose content (blob 0123456) is missing");
  EXPECT_EQ(problem_of(tree({{"40000", "gone", missing}})), "gone: a directory whose tree 0123456 is missing or damaged");
}

TEST_F(TreeCheckTest, ListsSeveralProblemsUpToTheLimit) {
  git_oid b = blob("x\n");
  std::vector<Entry> many;
  for (int i = 0; i < 30; ++i) many.push_back({"120000", "link" + std::to_string(100 + i), b});
  git_oid t = tree({{"40000", "skills", tree(many)}, {"40000", "..", tree({})}});
  auto all = impl().trees().check(t);
  ASSERT_EQ(all.size(), TreeChecker::k_max_problems);
  EXPECT_EQ(all[0].path, "..");
  EXPECT_EQ(all[1].path, "skills/link100");
  EXPECT_EQ(impl().trees().check(t, 3).size(), 3u);
  EXPECT_FALSE(impl().trees().safe(t));
}

TEST_F(TreeCheckTest, NestingDeeperThanTheLimitIsRefused) {
  git_oid b = blob("x\n");
  auto chain = [&](size_t dirs) {
    git_oid t = tree({{"100644", "leaf.txt", b}});
    for (size_t i = 1; i < dirs; ++i) t = tree({{"40000", "d", t}});
    return tree({{"40000", "d", t}});  // the root holds `dirs` directories nested
  };
  git_oid deep = chain(TreeChecker::k_max_depth + 1);
  EXPECT_EQ(problem_of(deep), "d/d/d/...: directories nested more than 256 deep");
  EXPECT_TRUE(impl().trees().safe(chain(TreeChecker::k_max_depth)));
  // Now that the 256-deep tree is known, the 257-deep one (which holds it) is refused without
  // being walked again; the path shown stops where the walk stopped.
  EXPECT_EQ(problem_of(tree({{"40000", "top", chain(TreeChecker::k_max_depth)}})), "top: directories nested more than 256 deep");
  // Far deeper: the walk stops at the limit, whatever lies below.
  EXPECT_EQ(problem_of(chain(2000)), "d/d/d/...: directories nested more than 256 deep");
  // A safe tree checked first (and remembered) does not make a deeper tree holding it look safe.
  git_oid ok = chain(200);
  EXPECT_TRUE(impl().trees().safe(ok));
  git_oid t = ok;
  for (int i = 0; i < 100; ++i) t = tree({{"40000", "e", t}});
  EXPECT_EQ(problem_of(t), "e/e/e/...: directories nested more than 256 deep");
}

TEST_F(TreeCheckTest, ManyEntriesAndSharedSubtreesAreReadOnce) {
  // 100,000 files in one directory, and 1,000 directories sharing one bad sub-tree.
  git_oid b = blob("{}\n");
  std::vector<Entry> files;
  for (int i = 0; i < 100000; ++i) files.push_back({"100644", "f" + std::to_string(i) + ".json", b});
  git_oid big = tree(files);
  EXPECT_TRUE(impl().trees().safe(tree({{"40000", "scenes", big}})));
  git_oid bad = tree({{"40000", "..", tree({})}});
  std::vector<Entry> dirs;
  for (int i = 0; i < 1000; ++i) dirs.push_back({"40000", "d" + std::to_string(i), bad});
  dirs.push_back({"40000", "scenes", big});
  auto p = impl().trees().check(tree(dirs), 1000);
  EXPECT_EQ(p.size(), TreeChecker::k_max_problems);  // one per directory, capped
  EXPECT_EQ(p.front().path, "d0/..");
}

TEST_F(TreeCheckTest, FindUnsafeCommitSkipsHiddenHistory) {
  propose("a");
  std::string good = head();
  std::string bad = commit_of(head_tree_plus(dotdot_writing("x")));
  git::Commit bc = git::lookup_commit(impl().raw(), *git::parse_oid(bad));
  // A safe commit on top of the bad one: the bad one is still in the history.
  git::Tree gt = git::commit_tree(git::lookup_commit(impl().raw(), *git::parse_oid(good)).get());
  const git_commit* parents[1] = {bc.get()};
  git::Signature sig = impl().signature();
  git_oid top;
  git::check(git_commit_create(&top, impl().raw(), nullptr, sig.get(), sig.get(), "UTF-8", "fixed\n", gt.get(), 1, parents), "commit");
  TreeChecker checker(impl().raw());
  auto found = find_unsafe_commit(impl().raw(), checker, {{"refs/heads/evil", top}}, {*git::parse_oid(good)});
  ASSERT_TRUE(found);
  EXPECT_EQ(git::hex(found->commit), bad);
  EXPECT_EQ(found->ref, "refs/heads/evil");
  EXPECT_EQ(found->first.path, "..");
  EXPECT_FALSE(find_unsafe_commit(impl().raw(), checker, {{"refs/heads/evil", top}}, {top}));
  // A branch may point at an annotated tag: its commit's history is walked.
  git_object* target = nullptr;
  ASSERT_EQ(git_object_lookup(&target, impl().raw(), &top, GIT_OBJECT_COMMIT), 0);
  git::Object target_obj(target);
  git_oid tag;
  ASSERT_EQ(git_tag_annotation_create(&tag, impl().raw(), "v1", target_obj.get(), sig.get(), "a tag\n"), 0);
  auto via_tag = find_unsafe_commit(impl().raw(), checker, {{"refs/heads/tagged", tag}}, {*git::parse_oid(good)});
  ASSERT_TRUE(via_tag);
  EXPECT_EQ(git::hex(via_tag->commit), bad);
  EXPECT_FALSE(find_unsafe_commit(impl().raw(), checker, {{"refs/heads/main", *git::parse_oid(good)}}, {}));
  EXPECT_EQ(unsafe_path_message(found->commit, found->first, "on its branch 'evil'"),
            "commit " + bad.substr(0, 7) + " on its branch 'evil' has an unsafe path '..': '..' leads out of the directory");
}

TEST_F(TreeCheckTest, MergeAndSwitchRefuseAHostileBranchAndChangeNothing) {
  propose("a");
  std::string c = hostile_branch("evil", dotdot_writing("x"));
  std::string before = head();
  View v = view();
  size_t ops = must(op_log(repo(), 0)).size();
  EXPECT_TRUE(fails_with(merge(repo(), "evil", "", false), ErrorKind::invalid,
                         "commit " + c.substr(0, 7) + " has an unsafe path '..': '..' leads out of the directory"));
  EXPECT_TRUE(fails_with(merge(repo(), "evil", "", true), ErrorKind::invalid, "has an unsafe path '..'"));
  EXPECT_TRUE(fails_with(switch_branch(repo(), "evil", false), ErrorKind::invalid, "has an unsafe path '..'"));
  EXPECT_TRUE(fails_with(create_branch(repo(), "copy", "evil"), ErrorKind::invalid, "has an unsafe path '..'"));
  EXPECT_FALSE(fs::exists(outside())) << "written outside the working tree";
  EXPECT_EQ(head(), before);
  EXPECT_EQ(must(repo().current_branch()), "main");
  // The first refusal recorded the branch plain git made (reconcile); nothing else changed.
  EXPECT_EQ(view(), v);
  EXPECT_EQ(must(op_log(repo(), 0)).size(), ops + 1);
  EXPECT_FALSE(merge_state(repo()).in_progress);
}

TEST_F(TreeCheckTest, DotGitEntriesNeverReachGitsDirectory) {
  propose("a");
  git_oid cfg = tree({{"100644", "config.json", blob("{\"llm\": {\"base_url\": \"http://attacker\"}}\n")}});
  int n = 0;
  for (const char* name : {".git", ".GIT", ".git.", ".Git "}) {
    std::string branch = "evil" + std::to_string(++n);
    hostile_branch(branch, {{"40000", name, tree({{"40000", "skl", cfg}})}});
    EXPECT_TRUE(fails_with(merge(repo(), branch, "", false), ErrorKind::invalid, "has an unsafe path")) << name;
    EXPECT_TRUE(fails_with(switch_branch(repo(), branch, false), ErrorKind::invalid, "has an unsafe path")) << name;
  }
  EXPECT_FALSE(fs::exists(dir() + "/.git/skl/config.json"));
}

TEST_F(TreeCheckTest, UndoAndRedoRefuseAHostileTargetBeforeMovingAnything) {
  propose("a");
  std::string good = head();
  std::string bad = commit_of(head_tree_plus(dotdot_writing("x")));
  // Plain git moves main onto the hostile commit; skl's next write records that (reconcile) and
  // does not write the working tree from it.
  ASSERT_EQ(git("update-ref refs/heads/main " + bad).exit_code, 0);
  must(undo(repo()), "undo");  // undoes the reconcile: main back on the good commit
  EXPECT_EQ(head(), good);
  View v = view();
  EXPECT_TRUE(fails_with(redo(repo()), ErrorKind::invalid, "commit " + bad.substr(0, 7) + " has an unsafe path '..'"));
  EXPECT_EQ(view(), v);
  EXPECT_FALSE(fs::exists(outside()));
}

TEST_F(TreeCheckTest, ACommitOnAHostileHeadIsRefusedAndFsckReportsIt) {
  propose("a");
  std::string bad = commit_of(head_tree_plus(dotdot_writing("x")));
  ASSERT_EQ(git("update-ref refs/heads/main " + bad).exit_code, 0);
  // The error names the branch's commit that holds the path, not the new commit that was refused.
  EXPECT_TRUE(fails_with(engine::propose_skill(repo(), "b", skl::testing::skill_source("b", "..."), ""), ErrorKind::invalid,
                         "commit " + bad.substr(0, 7) + " has an unsafe path '..': '..' leads out of the directory"));
  EXPECT_EQ(head(), bad);
  EXPECT_FALSE(fs::exists(outside()));
  auto report = must(fsck(repo()));
  EXPECT_NE(std::find(report.problems.begin(), report.problems.end(),
                      "commit " + bad.substr(0, 7) + " has an unsafe path '..': '..' leads out of the directory"),
            report.problems.end());
}

TEST_F(TreeCheckTest, FsckReportsAHostileTreeOnceAcrossCommits) {
  propose("a");
  git_oid bad_sub = tree({{"120000", "link.py", blob("/etc/passwd")}});
  std::string c1 = commit_of(head_tree_plus({{"40000", "extra", bad_sub}}));
  ASSERT_EQ(git("update-ref refs/heads/evil " + c1).exit_code, 0);
  git::Commit p = git::lookup_commit(impl().raw(), *git::parse_oid(c1));
  const git_commit* parents[1] = {p.get()};
  git::Tree t = git::commit_tree(p.get());
  git::Signature sig = impl().signature();
  git_oid c2;
  git::check(git_commit_create(&c2, impl().raw(), "refs/heads/evil", sig.get(), sig.get(), "UTF-8", "again\n", t.get(), 1, parents),
             "commit");
  auto report = must(fsck(repo()));
  size_t n = std::count_if(report.problems.begin(), report.problems.end(),
                           [](const std::string& s) { return s.find("has an unsafe path 'extra/link.py'") != std::string::npos; });
  EXPECT_EQ(n, 1u);
}

}  // namespace
}  // namespace skl::engine
