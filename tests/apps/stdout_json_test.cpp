// docs/cli.md: with --json, stdout carries exactly one JSON object (the run's summary) and
// nothing else, so scripts can pipe it to a parser; logs, progress and human-readable
// summaries go to stderr. Checked for every tool on a small real pipeline, with logging on
// (no --quiet), so that a stray printf to stdout anywhere on the way fails here.
#include <filesystem>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "handpose/eval/class_grouping.hpp"
#include "handpose/io/grasp_samples.hpp"
#include "testing/testing.hpp"

namespace handpose {
namespace {
namespace HANDPOSE_TEST_FILE_ID {

namespace fs = std::filesystem;

// Runs the tool with --json and returns its stdout parsed; fails unless the tool succeeds
// and stdout is one JSON object (one trailing newline allowed, nothing before or after).
nlohmann::json RunJson(const std::string& tool, std::vector<std::string> args) {
  args.push_back("--json");
  const auto r = testing::RunApp(tool, args);
  EXPECT_EQ(r.exit_code, 0) << tool << ": " << r.err;
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(r.out);  // throws on anything but exactly one JSON value
  } catch (const nlohmann::json::exception& e) {
    ADD_FAILURE() << tool << ": stdout is not one JSON value (" << e.what() << "):\n" << r.out.substr(0, 2000);
    return j;
  }
  EXPECT_TRUE(j.is_object()) << tool << ": " << r.out.substr(0, 500);
  EXPECT_FALSE(r.out.empty() || r.out.front() != '{') << tool << ": stdout does not start with the object";
  return j;
}

TEST(StdoutJson, EveryToolPrintsOneObjectAndNothingElse) {
  for (const char* tool : {"handpose-synth", "handpose-sync", "handpose-fit", "handpose-export", "handpose-crossval",
                           "handpose-analyze", "handpose-train"})
    if (!fs::exists(testing::BinDir() / tool)) GTEST_SKIP() << tool << " not built (-DHANDPOSE_WITH_TORCH=OFF)";
  testing::TempDir dir;
  const std::string d = dir.path().string();
  std::vector<std::string> tools_checked;
  const auto check = [&](const std::string& tool, const std::vector<std::string>& args) {
    RunJson(tool, args);
    tools_checked.push_back(tool);
  };
  // Estimation: simulate, synchronise, fit, export, plan a cross-validation.
  check("handpose-synth", {"estimation", "--scale", "0.1", "--seed", "5", "--sessions", "train", "--out", d + "/sim"});
  check("handpose-sync", {d + "/sim/train", "--out", d + "/s.h5"});
  check("handpose-fit", {"--data", d + "/s.h5", "--encoding", "linear", "--out", d + "/m.h5"});
  check("handpose-export", {"--model", d + "/m.h5", "--format", "runtime", "--out", d + "/m.hprt"});
  check("handpose-crossval", {"plan", "estimation", "--train", d + "/s.h5", "--test", d + "/s.h5", "--report", d + "/r"});
  // Prediction: a tiny VR recording set, its samples, one epoch of a tiny network.
  check("handpose-synth", {"grasp", "--experiment", "vr", "--scale", "0.02", "--seed", "3", "--out", d + "/vr"});
  std::vector<io::GraspSamples> parts;
  for (const auto& e : fs::directory_iterator(d + "/vr")) {
    if (!fs::exists(e.path() / "recording.toml")) continue;
    const std::string out = d + "/samples-" + e.path().filename().string() + ".h5";
    check("handpose-analyze", {"prepare-vr", e.path().string(), "--out", out});
    parts.push_back(io::ReadGraspSamples(out));
  }
  ASSERT_FALSE(parts.empty());
  // handpose-train wants every class it is told about to occur: these recordings' classes.
  io::WriteGraspSamples(d + "/vr.h5", eval::DropRareClasses(io::Concatenate(parts), 1));
  check("handpose-train", {"--data", d + "/vr.h5", "--network", "vr-gaze", "--out", d + "/model", "--epochs", "1",
                           "--lstm-hidden", "4", "--sequence-length", "4", "--dense", "4"});
  std::sort(tools_checked.begin(), tools_checked.end());
  tools_checked.erase(std::unique(tools_checked.begin(), tools_checked.end()), tools_checked.end());
  // Every tool in apps/ is covered (a new tool must be added above).
  std::vector<std::string> tools;
  for (const auto& e : fs::directory_iterator(testing::SourceDir() / "apps"))
    if (e.is_directory()) tools.push_back("handpose-" + e.path().filename().string());
  std::sort(tools.begin(), tools.end());
  EXPECT_EQ(tools_checked, tools);
}

}  // namespace HANDPOSE_TEST_FILE_ID
}  // namespace
}  // namespace handpose
