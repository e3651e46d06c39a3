#include "engine/core/file_util.h"

#include <gtest/gtest.h>

#include "engine/core/error.h"
#include "tests/support/temp_dir.h"

namespace skinmap {
namespace {

namespace fs = std::filesystem;
using testing::TempDir;

TEST(UnsafeRelativePath, AcceptsPlainRelativePaths) {
  EXPECT_EQ(unsafe_relative_path_reason("camera/000000.png"), "");
  EXPECT_EQ(unsafe_relative_path_reason("a/b..c/d.png"), "");  // ".." inside a name is fine
  EXPECT_EQ(unsafe_relative_path_reason("./camera.avi"), "");
}

TEST(UnsafeRelativePath, RejectsEveryWayOutOfTheBundle) {
  EXPECT_EQ(unsafe_relative_path_reason(""), "the path is empty");
  EXPECT_EQ(unsafe_relative_path_reason("/etc/passwd"), "the path is absolute");
  EXPECT_EQ(unsafe_relative_path_reason("../x.png"), "the path contains '..'");
  EXPECT_EQ(unsafe_relative_path_reason("camera/../../x.png"), "the path contains '..'");
  EXPECT_EQ(unsafe_relative_path_reason("camera/.."), "the path contains '..'");
  EXPECT_EQ(unsafe_relative_path_reason("camera\\x.png"), "the path contains a backslash");
  EXPECT_EQ(unsafe_relative_path_reason("C:/x.png"), "the path starts with a drive letter");
  EXPECT_EQ(unsafe_relative_path_reason(std::string("a\0b", 3)), "the path contains a NUL byte");
}

TEST(ResolvesInside, FollowsSymlinks) {
  TempDir dir;
  fs::create_directories(dir / "bundle/camera");
  testing::write_text_file(dir / "bundle/camera/a.png", "x");
  testing::write_text_file(dir / "outside.png", "y");
  fs::create_symlink(dir / "outside.png", dir / "bundle/camera/escape.png");
  fs::create_symlink("a.png", dir / "bundle/camera/inner.png");
  EXPECT_TRUE(resolves_inside(dir / "bundle", dir / "bundle/camera/a.png"));
  EXPECT_TRUE(resolves_inside(dir / "bundle", dir / "bundle/camera/inner.png"));
  EXPECT_FALSE(resolves_inside(dir / "bundle", dir / "bundle/camera/escape.png"));
  EXPECT_FALSE(resolves_inside(dir / "bundle", dir / "bundle/../outside.png"));
}

TEST(WriteFileAtomically, ReplacesContentAndLeavesNoTemporary) {
  TempDir dir;
  write_file_atomically(dir / "a.json", "first");
  write_file_atomically(dir / "a.json", "second");
  EXPECT_EQ(testing::read_text_file(dir / "a.json"), "second");
  int files = 0;
  for ([[maybe_unused]] const auto& entry : fs::directory_iterator(dir.path())) ++files;
  EXPECT_EQ(files, 1);
}

TEST(WriteFileAtomically, FailsClearlyWhenTheFolderIsMissing) {
  TempDir dir;
  try {
    write_file_atomically(dir / "missing/a.json", "x");
    FAIL() << "expected an Error";
  } catch (const Error& e) {
    EXPECT_EQ(e.kind(), ErrorKind::kIo);
    EXPECT_NE(std::string(e.what()).find("missing"), std::string::npos);
  }
}

TEST(ReadFileLimited, RefusesFilesOverTheLimitBeforeReading) {
  TempDir dir;
  testing::write_text_file(dir / "big.json", std::string(2048, 'x'));
  EXPECT_EQ(read_file_limited(dir / "big.json", 4096).size(), 2048u);
  try {
    read_file_limited(dir / "big.json", 1024);
    FAIL() << "expected an Error";
  } catch (const Error& e) {
    EXPECT_EQ(e.kind(), ErrorKind::kLimitExceeded);
    EXPECT_NE(e.reason().find("2048 bytes"), std::string::npos);
  }
  EXPECT_THROW(read_file_limited(dir / "nothing.json", 1024), Error);
}

}  // namespace
}  // namespace skinmap
