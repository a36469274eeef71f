#include "handpose/core/atomic_file.hpp"

#include <gtest/gtest.h>

#include "handpose/core/error.hpp"
#include "testing/testing.hpp"

namespace handpose {
namespace {
namespace HANDPOSE_TEST_FILE_ID {

TEST(AtomicOutput, NothingAppearsUntilCommit) {
  testing::TempDir tmp;
  const auto target = tmp / "sub" / "out.txt";
  {
    AtomicOutput out(target);
    testing::WriteText(out.temp_path(), "partial");
    EXPECT_FALSE(std::filesystem::exists(target));
    // Destroyed without Commit: as if an error was thrown mid-write.
  }
  EXPECT_FALSE(std::filesystem::exists(target));
  EXPECT_TRUE(std::filesystem::is_empty(target.parent_path()));
}

TEST(AtomicOutput, CommitReplacesExisting) {
  testing::TempDir tmp;
  const auto target = tmp / "out.txt";
  WriteFileAtomic(target, "old");
  WriteFileAtomic(target, "new content");
  EXPECT_EQ(ReadFile(target), "new content");
}

TEST(ReadFile, MissingFileNamesPath) {
  try {
    ReadFile("/nonexistent/handpose/file.toml");
    FAIL() << "expected IoError";
  } catch (const IoError& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/handpose/file.toml"), std::string::npos);
  }
}

}  // namespace HANDPOSE_TEST_FILE_ID
}  // namespace
}  // namespace handpose
