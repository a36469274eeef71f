// The real handpose-sync binary: success (file, --json summary, printed offset and
// margin), a missing file, non-overlapping logs, an unknown descriptor key.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "handpose/io/formats.hpp"
#include "handpose/io/h5_file.hpp"
#include "sim_session.hpp"
#include "testing/testing.hpp"

namespace handpose::sync {
namespace {
namespace HANDPOSE_TEST_FILE_ID {

using handpose::testing::RunApp;
using handpose::testing::TempDir;

TEST(SyncCli, SynchronizesASessionAndReportsTheOffset) {
  TempDir dir;
  test::SimOptions o;
  o.seed = 21;
  o.mocap_s = 90.0;
  o.markers = false;
  o.offset_s = -2.5;
  test::SimulateSession(o, dir / "s");
  const auto out = dir / "s.h5";
  const auto r = RunApp("handpose-sync", {(dir / "s").string(), "--out", out.string(), "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  // The human-readable summary is on stderr; stdout is the --json object alone.
  EXPECT_NE(r.err.find("margin to the second-best basin"), std::string::npos) << r.err;
  const nlohmann::json j = nlohmann::json::parse(r.out);
  EXPECT_NEAR(j["offset_s"].get<double>(), -2.5, 0.003);
  EXPECT_GT(j["margin"].get<double>(), 0.1);
  // The clock at the data's reference time: the offset line evaluated there, and no less
  // certain than at touch time 0 (it is the best-determined point of the line).
  const double t_ref = j["reference_touch_time_s"].get<double>();
  EXPECT_GT(t_ref, 0.0);
  EXPECT_NEAR(j["reference_offset_s"].get<double>(), j["offset_s"].get<double>() + j["drift_ppm"].get<double>() * 1e-6 * t_ref, 1e-9);
  EXPECT_GT(j["reference_offset_se_s"].get<double>(), 0.0);
  EXPECT_LE(j["reference_offset_se_s"].get<double>(), j["offset_se_s"].get<double>() * (1 + 1e-9));
  // The event clock fit ran and reports its uncertainty.
  EXPECT_NE(r.err.find("touch-down and"), std::string::npos) << r.err;
  EXPECT_TRUE(j["event_refinement"].get<bool>());
  EXPECT_GT(j["offset_se_s"].get<double>(), 0.0);
  EXPECT_LT(j["offset_se_s"].get<double>(), 0.01);
  EXPECT_GT(j["events_matched"].get<int>(), 16);
  EXPECT_EQ(j["clock_source"].get<std::string>(), "trajectory");
  EXPECT_NE(r.err.find("from the paths of"), std::string::npos) << r.err;
  EXPECT_EQ(j["trial_source"].get<std::string>(), "contact_gaps");
  EXPECT_GT(j["trials"].get<int>(), 1);
  io::H5Reader h5(out, io::kSessionFormat, io::kSessionFormatVersion);
  const Provenance p = h5.ReadProvenance();
  EXPECT_EQ(p.tool, "handpose-sync");
  EXPECT_GE(p.inputs.size(), 4u);  // descriptor, mocap, touch log, hand model
  for (const auto& in : p.inputs) EXPECT_EQ(in.sha256.size(), 64u);
}

TEST(SyncCli, AnUnusableOutIsRefusedBeforeReadingTheSession) {
  // Checked first: the session does not even exist, and the --out error wins.
  TempDir dir;
  const auto r = RunApp("handpose-sync", {(dir / "nothing").string(), "--out", dir.path().string()});
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_NE(r.err.find("--out " + dir.path().string() + ": is a directory"), std::string::npos) << r.err;
  EXPECT_EQ(r.err.find("descriptor"), std::string::npos) << r.err;
}

TEST(SyncCli, MissingFilesAndNonOverlapFail) {
  TempDir dir;
  auto r = RunApp("handpose-sync", {(dir / "nothing").string(), "--out", (dir / "x.h5").string()});
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.err.find("session descriptor not found"), std::string::npos) << r.err;

  test::SimOptions o;
  o.seed = 22;
  o.mocap_s = 40.0;
  o.markers = false;
  o.offset_s = 1.0;
  test::SimulateSession(o, dir / "s");
  std::filesystem::remove(dir / "s" / "mocap.c3d");
  r = RunApp("handpose-sync", {(dir / "s").string(), "--out", (dir / "x.h5").string()});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("mocap.c3d"), std::string::npos) << r.err;

  // The touch log recorded 100 s later on its clock: nothing overlaps within +-15 s.
  test::SimOptions a = o;
  a.seed = 23;
  a.offset_s = 0.0;
  a.tuio = false;
  test::SimulateSession(a, dir / "a");
  test::ShiftTouchCsv(dir / "a" / "touch.csv", 100.0);
  std::string toml = handpose::testing::ReadText(dir / "a" / "session.toml");
  r = RunApp("handpose-sync", {(dir / "a").string(), "--out", (dir / "x.h5").string()});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("do not overlap"), std::string::npos) << r.err;
  EXPECT_FALSE(std::filesystem::exists(dir / "x.h5"));

  toml.replace(toml.find("[sync]"), 6, "[sync]\nmax_ofset_s = 3");
  handpose::testing::WriteText(dir / "a" / "session.toml", toml);
  r = RunApp("handpose-sync", {(dir / "a").string(), "--out", (dir / "x.h5").string()});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("[sync]: unknown key 'max_ofset_s' (line"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("did you mean 'max_offset_s'?"), std::string::npos) << r.err;
}

}  // namespace HANDPOSE_TEST_FILE_ID
}  // namespace
}  // namespace handpose::sync
