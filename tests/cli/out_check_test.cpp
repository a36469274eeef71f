// CheckOutputFile / CheckOutputFolder: the --out checks every writing tool runs
// before its work (an unusable --out used to be found only after all of it).
#include <filesystem>
#include <functional>
#include <string>

#include <gtest/gtest.h>

#include "handpose/cli/app.hpp"
#include "handpose/core/error.hpp"
#include "testing/testing.hpp"

namespace handpose::cli {
namespace {
namespace HANDPOSE_TEST_FILE_ID {

using handpose::testing::TempDir;
using handpose::testing::WriteText;

// "usage: ..." or "io: ..." by the error's kind (the exit code differs: 2 or 1).
std::string UsageMessage(const std::function<void()>& check) {
  try {
    check();
  } catch (const UsageError& e) {
    return std::string("usage: ") + e.what();
  } catch (const IoError& e) {
    return std::string("io: ") + e.what();
  }
  return "";
}

TEST(OutCheck, AcceptsWritableTargetsAndLeavesNothingBehind) {
  TempDir tmp;
  EXPECT_NO_THROW(CheckOutputFile(tmp / "x.h5"));
  EXPECT_NO_THROW(CheckOutputFile(tmp / "new" / "deeper" / "x.h5"));  // folders are created later
  EXPECT_NO_THROW(CheckOutputFolder(tmp / "out"));
  EXPECT_NO_THROW(CheckOutputFolder(tmp.path()));  // an existing folder is fine
  WriteText(tmp / "existing.h5", "old");
  EXPECT_NO_THROW(CheckOutputFile(tmp / "existing.h5"));  // replaced atomically later
  std::size_t entries = 0;
  for ([[maybe_unused]] const auto& e : std::filesystem::directory_iterator(tmp.path())) ++entries;
  EXPECT_EQ(entries, 1u);  // the write probe is removed, no folder was created
}

TEST(OutCheck, RefusesADirectoryAsFileAndAFileAsFolder) {
  TempDir tmp;
  std::string e = UsageMessage([&] { CheckOutputFile(tmp.path(), "--out"); });
  EXPECT_EQ(e, "usage: --out " + tmp.path().string() + ": is a directory, expected an output file");
  WriteText(tmp / "file", "x");
  e = UsageMessage([&] { CheckOutputFolder(tmp / "file", "--report"); });
  EXPECT_EQ(e.rfind("usage: --report", 0), 0u) << e;
  EXPECT_NE(e.find("is not a directory"), std::string::npos) << e;
  // Under a regular file nothing can be created.
  e = UsageMessage([&] { CheckOutputFile(tmp / "file" / "x.h5"); });
  EXPECT_EQ(e.rfind("io: ", 0), 0u) << e;
  EXPECT_NE(e.find("is not a directory"), std::string::npos) << e;
  e = UsageMessage([&] { CheckOutputFolder(tmp / "file" / "sub"); });
  EXPECT_EQ(e.rfind("io: ", 0), 0u) << e;
  EXPECT_NE(e.find("is not a directory"), std::string::npos) << e;
}

TEST(OutCheck, RefusesAFolderThatCannotBeWritten) {
  // /proc refuses file creation even for root, unlike a chmod-ed folder.
  const std::string e = UsageMessage([] { CheckOutputFile("/proc/handpose-out.h5"); });
  EXPECT_EQ(e.rfind("io: ", 0), 0u) << e;
  EXPECT_NE(e.find("cannot create files in /proc"), std::string::npos) << e;
}

}  // namespace HANDPOSE_TEST_FILE_ID
}  // namespace
}  // namespace handpose::cli
