#include "repo_format/tree_path.h"

#include <gtest/gtest.h>

#include <string>

namespace skl::format {
namespace {

using namespace std::string_literals;

std::string why(std::string_view name, unsigned mode = k_mode_blob) {
  auto p = tree_entry_problem(name, mode);
  return p ? *p : "";
}

TEST(TreePath, PlainNamesAndModesAreAllowed) {
  for (const char* name : {"skl.json", "skills", "move_block.py", "tk-0123456789abcdef.json", "two_blocks.json", ".gitignore",
                           ".gitattributes", ".github", ".gitx", "git", "git~2", "my.git", "...", ".. ", " ..", ".skl",
                           "caf\xc3\xa9", "\xe2\x82\xac", "\xf0\x9f\xa4\x96", "a b", "with:colon"}) {
    EXPECT_EQ(path_component_problem(name), std::nullopt) << name;
    EXPECT_EQ(tree_entry_problem(name, k_mode_blob), std::nullopt) << name;
  }
  EXPECT_EQ(tree_entry_problem("skills", k_mode_tree), std::nullopt);
  EXPECT_EQ(tree_entry_problem("run.sh", k_mode_blob_executable), std::nullopt);
  EXPECT_EQ(tree_entry_problem("old.py", k_mode_blob_group_writable), std::nullopt);
  EXPECT_EQ(tree_entry_problem(std::string(k_max_name_bytes, 'a'), k_mode_blob), std::nullopt);
}

TEST(TreePath, DotAndDotDotAndEmpty) {
  EXPECT_EQ(why(""), "an empty name");
  EXPECT_EQ(why("."), "'.' is the directory itself");
  EXPECT_EQ(why(".."), "'..' leads out of the directory");
  EXPECT_EQ(why("..", k_mode_tree), "'..' leads out of the directory");
}

TEST(TreePath, DotGitInEverySpelling) {
  EXPECT_EQ(why(".git", k_mode_tree), "'.git' is git's own directory");
  for (const char* name : {".GIT", ".Git", ".gIt", ".git.", ".git..", ".git ", ".git  ", ".Git. .", ".git. . .", ".GIT::$INDEX_ALLOCATION",
                           ".git:stream", "git~1", "GIT~1", "Git~1.", "git~1 ",
                           ".g\xe2\x80\x8cit",           // U+200C ZERO WIDTH NON-JOINER, ignored by HFS+
                           "\xef\xbb\xbf.git",           // U+FEFF at the start
                           ".git\xe2\x80\x8f",           // U+200F at the end
                           ".gi\xe2\x81\xaft"}) {        // U+206F
    auto p = tree_entry_problem(name, k_mode_tree);
    ASSERT_TRUE(p) << name;
    EXPECT_NE(p->find("another spelling of '.git'"), std::string::npos) << *p;
    EXPECT_TRUE(tree_entry_problem(name, k_mode_blob)) << "as a file too: " << name;
  }
  // Near misses stay allowed.
  for (const char* name : {".gitx", ".git.x", ".git x", "x.git", "git~11", "git~1x", ".gi", ".g\xe2\x80\x8bit"}) {
    EXPECT_EQ(path_component_problem(name), std::nullopt) << name;
  }
}

TEST(TreePath, SeparatorsAndControlCharacters) {
  EXPECT_EQ(why("a/b"), "a name with '/' in it");
  EXPECT_EQ(why("../x"), "a name with '/' in it");
  EXPECT_EQ(why("a\\b"), "a name with '\\' in it (a directory separator on Windows)");
  EXPECT_EQ(why("..\\..\\x"), "a name with '\\' in it (a directory separator on Windows)");
  EXPECT_EQ(why("a\0b"s), "a name with the control character \\x00 in it");
  EXPECT_EQ(why("a\nb"), "a name with the control character \\x0a in it");
  EXPECT_EQ(why("\x1b[2J"), "a name with the control character \\x1b in it");
  EXPECT_EQ(why("del\x7f"), "a name with the control character \\x7f in it");
  EXPECT_EQ(why("csi\xc2\x9b"), "a name with the control character U+009B in it");
  for (int c = 1; c < 0x20; ++c) EXPECT_TRUE(tree_entry_problem("x" + std::string(1, static_cast<char>(c)), k_mode_blob)) << c;
}

TEST(TreePath, InvalidUtf8) {
  for (std::string name : {"\xff"s, "a\x80"s, "\xc3"s, "\xc3("s, "\xe2\x82"s, "\xc0\xae"s /* overlong '.' */,
                           "\xe0\x80\xae"s /* overlong '.' */, "\xed\xa0\x80"s /* surrogate */, "\xf4\x90\x80\x80"s /* > U+10FFFF */,
                           "\xf8\x88\x80\x80\x80"s}) {
    EXPECT_EQ(why(name), "a name that is not valid UTF-8") << display_path(name);
  }
}

TEST(TreePath, TooLong) {
  EXPECT_EQ(why(std::string(k_max_name_bytes + 1, 'a')), "a name longer than 255 bytes");
}

TEST(TreePath, ModesOtherThanFilesAndDirectoriesAreRefused) {
  EXPECT_EQ(why("scenes", k_mode_symlink), "a symbolic link (mode 120000); skl writes only plain files and directories");
  EXPECT_EQ(why("move.py", k_mode_symlink), "a symbolic link (mode 120000); skl writes only plain files and directories");
  EXPECT_EQ(why("vendor", k_mode_gitlink), "a submodule (mode 160000); skl writes only plain files and directories");
  EXPECT_EQ(why("x", 0100600), "an entry of unknown mode 100600");
  EXPECT_EQ(why("x", 0), "an entry of unknown mode 000000");
  // The name is reported first: it is what makes the entry dangerous wherever it points.
  EXPECT_EQ(why("..", k_mode_symlink), "'..' leads out of the directory");
}

TEST(TreePath, DisplayPathEscapesWhatATerminalActsOn) {
  EXPECT_EQ(display_path("skills/move.py"), "skills/move.py");
  EXPECT_EQ(display_path("caf\xc3\xa9/\xf0\x9f\xa4\x96"), "caf\xc3\xa9/\xf0\x9f\xa4\x96");
  EXPECT_EQ(display_path("a\x1b[2Jb"), "a\\x1b[2Jb");
  EXPECT_EQ(display_path("bad\xff\xfe"), "bad\\xff\\xfe");
  EXPECT_EQ(display_path("c1\xc2\x9b" "x"), "c1\\xc2\\x9bx");
  EXPECT_EQ(display_path("nul\0x"s), "nul\\x00x");
  EXPECT_EQ(display_path("a\\b"), "a\\\\b");
  EXPECT_EQ(display_path("\xe2\x82"), "\\xe2\\x82");
  // Whatever the input, the result is printable ASCII or valid UTF-8 above U+009F.
  std::string all;
  for (int c = 0; c < 256; ++c) all.push_back(static_cast<char>(c));
  std::string shown = display_path(all);
  for (unsigned char c : shown) EXPECT_TRUE(c >= 0x20 && c != 0x7f && c < 0x80) << static_cast<int>(c);
}

}  // namespace
}  // namespace skl::format
