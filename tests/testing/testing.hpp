// Shared test helpers: temporary folders, the real-data fixtures folder, running
// the real binaries, and Debian's Python for independent reference computations.
#pragma once

#include <filesystem>
#include <string>
#include <typeinfo>
#include <vector>

#include <gtest/gtest.h>

#include "handpose/core/error.hpp"

namespace handpose::testing {

// A fresh folder under the system temp dir, removed at destruction.
class TempDir {
 public:
  TempDir();
  ~TempDir();
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  const std::filesystem::path& path() const { return path_; }
  std::filesystem::path operator/(const std::string& leaf) const { return path_ / leaf; }

 private:
  std::filesystem::path path_;
};

std::filesystem::path SourceDir();  // $HANDPOSE_SOURCE_DIR (set by ctest).
std::filesystem::path BinDir();     // $HANDPOSE_BIN_DIR: the built apps.
// ../shared/fixtures beside the checkout, or "" when absent (tests then GTEST_SKIP).
std::filesystem::path FixturesDir();

struct ProcessResult {
  int exit_code = -1;
  std::string out;
  std::string err;
};
// Runs argv[0] (a path) with the given arguments; captures stdout and stderr.
ProcessResult RunProcess(const std::vector<std::string>& argv, const std::string& stdin_text = "");
// Runs a built handpose app by name, e.g. RunApp("handpose-fit", {"--help"}).
ProcessResult RunApp(const std::string& app, const std::vector<std::string>& args);
// Debian's interpreter, which sees python3-numpy/h5py/scipy/torch. Empty if missing.
std::string DebianPython();
bool DebianPythonHas(const std::string& module);

// Runs `run` and checks that it throws an E whose message contains every fragment. No
// throw, or a missing fragment, fails the test; another exception type escapes (gtest
// reports it as a failure too).
template <typename E = InputError, typename F>
void ExpectError(F&& run, const std::vector<std::string>& fragments) {
  try {
    run();
    ADD_FAILURE() << "no " << typeid(E).name() << " thrown; expected one mentioning '"
                  << (fragments.empty() ? std::string() : fragments.front()) << "'";
  } catch (const E& e) {
    const std::string what = e.what();
    for (const std::string& f : fragments) EXPECT_NE(what.find(f), std::string::npos) << "'" << f << "' not in: " << what;
  }
}
template <typename F>
void ExpectInputError(F&& run, const std::vector<std::string>& fragments) {
  ExpectError<InputError>(std::forward<F>(run), fragments);
}

void WriteText(const std::filesystem::path& path, const std::string& text);
std::string ReadText(const std::filesystem::path& path);

}  // namespace handpose::testing

namespace handpose::testing {
// True in CI ($CI is "true" or "1"; .ci/run sets it): there a missing fixtures folder or
// Python module means the machine is set up wrong, and a skip would hide that.
bool InCi();
}  // namespace handpose::testing

// Skips the current test with `message` (ctest reports it as skipped), or fails it in CI.
#define HANDPOSE_SKIP_UNLESS_CI(message)                                                   \
  do {                                                                                     \
    if (::handpose::testing::InCi()) FAIL() << message << " (CI=true: a failure, not a skip)"; \
    GTEST_SKIP() << message;                                                               \
  } while (0)

// The real-data fixtures (../shared/fixtures): skipped without them, a failure in CI.
#define HANDPOSE_REQUIRE_FIXTURES()                                                        \
  do {                                                                                     \
    if (::handpose::testing::FixturesDir().empty())                                        \
      HANDPOSE_SKIP_UNLESS_CI("real-data fixtures not found (../shared/fixtures beside the " \
                              "checkout, or $HANDPOSE_FIXTURES)");                         \
  } while (0)

// A module of Debian's /usr/bin/python3 (an independent reference): as above.
#define HANDPOSE_REQUIRE_PYTHON_MODULE(mod)                                                \
  do {                                                                                     \
    if (!::handpose::testing::DebianPythonHas(mod))                                        \
      HANDPOSE_SKIP_UNLESS_CI("Debian python3 module '" << (mod) << "' not installed "     \
                              "(scripts/install-deps installs it)");                       \
  } while (0)
