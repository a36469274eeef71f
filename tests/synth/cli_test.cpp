// The real handpose-synth binary: a small run succeeds and writes what it reports;
// bad options and an unwritable output folder give the documented exit codes.
#include <filesystem>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "testing/testing.hpp"

namespace handpose::synth {
namespace {
namespace HANDPOSE_TEST_FILE_ID {

namespace fs = std::filesystem;
using handpose::testing::RunApp;

TEST(SynthCli, SmallRunSucceeds) {
  testing::TempDir dir;
  const auto r = RunApp("handpose-synth", {"estimation", "--out", dir.path().string(), "--scale", "0.02", "--seed", "3",
                                           "--offset", "1.5", "--json", "--quiet"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const nlohmann::json j = nlohmann::json::parse(r.out);
  EXPECT_TRUE(j.at("ok").get<bool>());
  EXPECT_EQ(j.at("seed").get<int>(), 3);
  for (const std::string s : {"train", "test"}) {
    const auto& session = j.at("sessions").at(s);
    EXPECT_DOUBLE_EQ(session.at("offset_s").get<double>(), 1.5);
    EXPECT_GT(session.at("protocol_frames").get<int>(), 0);
    EXPECT_GT(session.at("mocap_frames").get<int>(), session.at("touch_frames").get<int>());
    for (const auto& f : session.at("files")) EXPECT_TRUE(fs::exists(f.get<std::string>())) << f;
  }
  EXPECT_TRUE(fs::exists(dir / "train" / "mocap.c3d"));
  EXPECT_TRUE(fs::exists(dir / "test" / "touch.osc"));
  EXPECT_TRUE(fs::exists(dir / "truth" / "test.h5"));
  EXPECT_GT(j.at("wall_s").get<double>(), 0.0);
}

TEST(SynthCli, BadScaleIsAUsageError) {
  testing::TempDir dir;
  for (const std::string bad : {"-1", "0", "abc", "5"}) {
    const auto r = RunApp("handpose-synth", {"estimation", "--out", dir.path().string(), "--scale", bad});
    EXPECT_EQ(r.exit_code, 2) << bad << ": " << r.err;
    EXPECT_NE(r.err.find("scale"), std::string::npos) << r.err;
  }
  const auto r = RunApp("handpose-synth", {"estimation", "--out", dir.path().string(), "--mocap-format", "trc"});
  EXPECT_EQ(r.exit_code, 2) << r.err;
}

TEST(SynthCli, OutThatIsAFileIsRefusedBeforeSimulating) {
  testing::TempDir dir;
  testing::WriteText(dir / "a_file", "not a folder\n");
  // A scale that would take minutes: the refusal comes first.
  const auto r = RunApp("handpose-synth", {"estimation", "--out", (dir / "a_file").string(), "--scale", "1"});
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_NE(r.err.find("exists and is not a directory"), std::string::npos) << r.err;
  EXPECT_EQ(testing::ReadText(dir / "a_file"), "not a folder\n");
}

TEST(SynthCli, UnwritableOutIsARuntimeError) {
  testing::TempDir dir;
  testing::WriteText(dir / "a_file", "not a folder\n");
  const fs::path out = dir / "a_file" / "sessions";
  const auto r = RunApp("handpose-synth", {"estimation", "--out", out.string(), "--scale", "0.02"});
  EXPECT_EQ(r.exit_code, 1) << r.err;
  EXPECT_NE(r.err.find(out.string()), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(out));
}

}  // namespace HANDPOSE_TEST_FILE_ID
}  // namespace
}  // namespace handpose::synth
