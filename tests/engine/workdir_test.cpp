// The working-tree writer (engine/workdir.cpp) against hostile HEADs and against symbolic links
// already in the working tree: nothing is written, read or removed through a link.
#include "engine/workdir.h"

#include <gtest/gtest.h>

#include <filesystem>

#include "engine/skills.h"
#include "tests/engine/hostile_trees.h"

namespace skl::engine {
namespace {

namespace fs = std::filesystem;
using skl::testing::fails_with;
using skl::testing::must;
using skl::testing::read_file;
using skl::testing::write_file;

class WorkdirTest : public skl::testing::HostileTrees {};

TEST_F(WorkdirTest, AHostileHeadMovedByPlainGitIsNotWritten) {
  propose("a");
  std::string bad = commit_of(head_tree_plus(dotdot_writing("x")));
  ASSERT_EQ(git("update-ref refs/heads/main " + bad).exit_code, 0);
  // Every write ends by bringing the working tree to HEAD.
  ASSERT_TRUE(impl().write_op("test", "a write that moves nothing", [](Writer&) -> Status { return ok(); }));
  auto warnings = repo().take_warnings();
  ASSERT_FALSE(warnings.empty());
  EXPECT_NE(warnings.back().message.find("the working tree was not updated"), std::string::npos) << warnings.back().message;
  EXPECT_NE(warnings.back().message.find("has an unsafe path '..'"), std::string::npos) << warnings.back().message;
  EXPECT_FALSE(fs::exists(outside()));
}

class WorkingTreeLinks : public skl::testing::RepoTest {
 protected:
  std::string outside_dir() {
    std::string d = m_tmp / "outside";
    fs::create_directories(d);
    return d;
  }
  Status commit_files(const std::vector<FileEdit>& edits) {
    format::CommitMessage m;
    m.subject = "test commit";
    return impl().write_op("test", "test commit", [&](Writer& w) -> Status {
      auto r = w.commit(edits, m);
      if (!r) return r.error();
      return ok();
    });
  }
  std::string warnings_text() {
    std::string s;
    for (const auto& w : repo().take_warnings()) s += w.message + "\n";
    return s;
  }
};

TEST_F(WorkingTreeLinks, ASymlinkedDirectoryIsNotWrittenThrough) {
  std::string out = outside_dir();
  fs::create_directory_symlink(out, dir() + "/scenes");
  ASSERT_TRUE(commit_files({{"scenes/two.json", "{}\n"}}));
  EXPECT_FALSE(fs::exists(out + "/two.json")) << "written through the link";
  EXPECT_TRUE(fs::is_symlink(dir() + "/scenes"));
  EXPECT_NE(warnings_text().find("'scenes/two.json' in the working tree was left as it is: 'scenes' is a symbolic link"),
            std::string::npos);
  EXPECT_EQ(file_at("scenes/two.json"), "{}\n");  // the commit itself is made
}

TEST_F(WorkingTreeLinks, ASymlinkedSkillFileIsNotWrittenOrRemovedThrough) {
  propose("a");
  std::string target = outside_dir() + "/precious.txt";
  write_file(target, "mine\n");
  fs::remove(dir() + "/skills/a.py");
  fs::create_symlink(target, dir() + "/skills/a.py");
  edit("a", "return 1");
  EXPECT_EQ(read_file(target), "mine\n");
  EXPECT_TRUE(fs::is_symlink(dir() + "/skills/a.py"));
  EXPECT_NE(warnings_text().find("'skills/a.py' in the working tree was left as it is: it is a symbolic link"), std::string::npos);
  must(engine::remove_skill(repo(), "a", ""), "rm");
  EXPECT_TRUE(fs::exists(target));
  EXPECT_EQ(read_file(target), "mine\n");
}

TEST_F(WorkingTreeLinks, ADirectoryLinkIsNotRemovedThrough) {
  propose("a");
  // skills/ replaced by a link to a directory holding the same file: removing the skill must not
  // delete the file over there.
  std::string out = outside_dir();
  write_file(out + "/a.py", read_file(dir() + "/skills/a.py"));
  write_file(out + "/a.json", read_file(dir() + "/skills/a.json"));
  fs::remove_all(dir() + "/skills");
  fs::create_directory_symlink(out, dir() + "/skills");
  must(engine::remove_skill(repo(), "a", ""), "rm");
  EXPECT_TRUE(fs::exists(out + "/a.py"));
  EXPECT_TRUE(fs::exists(out + "/a.json"));
  EXPECT_NE(warnings_text().find("'skills' is a symbolic link"), std::string::npos);
}

TEST_F(WorkingTreeLinks, FilesAreStillWrittenAndRemoved) {
  ASSERT_TRUE(commit_files({{"scenes/deep/two.json", "{}\n"}}));
  EXPECT_EQ(read_file(dir() + "/scenes/deep/two.json"), "{}\n");
  ASSERT_TRUE(commit_files({{"scenes/deep/two.json", std::nullopt}}));
  EXPECT_FALSE(fs::exists(dir() + "/scenes"));  // emptied directories go too
  EXPECT_EQ(warnings_text(), "");
}

TEST_F(WorkingTreeLinks, ReadingRefusesLinks) {
  std::string out = outside_dir();
  write_file(out + "/secret.json", "{\"secret\": 1}\n");
  write_file(dir() + "/scenes/plain.json", "{}\n");
  EXPECT_EQ(must(read_working_file(repo(), "scenes/plain.json")), std::optional<std::string>("{}\n"));
  EXPECT_EQ(must(read_working_file(repo(), "scenes/none.json")), std::nullopt);
  EXPECT_EQ(must(read_working_file(repo(), "scenes/../skl.json")), std::nullopt);
  fs::create_symlink(out + "/secret.json", dir() + "/scenes/link.json");
  EXPECT_TRUE(fails_with(read_working_file(repo(), "scenes/link.json"), ErrorKind::invalid,
                         "'scenes/link.json' in the working tree is not read: it is a symbolic link"));
  fs::remove_all(dir() + "/scenes");
  fs::create_directory_symlink(out, dir() + "/scenes");
  EXPECT_TRUE(fails_with(read_working_file(repo(), "scenes/secret.json"), ErrorKind::invalid, "'scenes' is a symbolic link"));
}

}  // namespace
}  // namespace skl::engine
