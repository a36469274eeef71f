// The real handpose-analyze binary: each subcommand on a small recording built
// here, and the exit codes for a missing folder, a bad option and bad data.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "handpose/io/grasp_samples.hpp"
#include "handpose/report/figure.hpp"
#include "synthetic_recording.hpp"

namespace handpose::gaze {
namespace {
namespace HANDPOSE_TEST_FILE_ID {

namespace fs = std::filesystem;
using testing::RunApp;

fs::path BuildScenario(const fs::path& dir) {
  const double home_x = 0.15, home_y = 0.85;
  const auto gaze = test::ScriptGaze({{0, home_x, home_y},
                                      {3.0 - 0.726 - 0.04, 0.52, 0.50},
                                      {4.2, home_x, home_y},
                                      {7.5 - 0.56 - 0.04, 0.52, 0.30},
                                      {8.7, home_x, home_y}},
                                     9.9);
  test::SceneSpec scene;
  scene.num_frames = 10 * 24;
  scene.hand_at = [](int k) { return cv::Point2d(130 - 0.3 * k, 100 - 0.1 * k); };
  test::BuildRecording(dir / "s1_o1", scene, gaze, {{"body_normal", 2.0, 3.0, 4.5}, {"neck_normal", 6.5, 7.5, 9.0}});
  return dir;
}

TEST(AnalyzeCli, GazeLeadHeatmapsPrepareAndSegmenter) {
  testing::TempDir tmp;
  const fs::path data = BuildScenario(tmp / "data");
  auto r = RunApp("handpose-analyze", {"gaze-lead", data.string(), "--out", (tmp / "lead").string(), "--json", "--quiet"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  auto j = nlohmann::json::parse(r.out);
  EXPECT_TRUE(j["ok"].get<bool>());
  EXPECT_EQ(j["grasps"].get<int>(), 2);
  EXPECT_EQ(j["found"].get<int>(), 2);
  EXPECT_NEAR(j["mean_lead_s"].get<double>(), (0.726 + 0.56) / 2, 1.0 / 24);
  EXPECT_TRUE(report::ReadPngInfo(tmp / "lead" / "gaze-lead.png").valid);
  EXPECT_TRUE(fs::exists(tmp / "lead" / "gaze-lead.svg"));
  EXPECT_TRUE(fs::exists(tmp / "lead" / "gaze-lead-table.md"));
  EXPECT_NE(testing::ReadText(tmp / "lead" / "gaze_lead.csv").find("body_normal"), std::string::npos);

  r = RunApp("handpose-analyze", {"heatmaps", data.string(), "--out", (tmp / "heat").string(), "--tile-width", "80",
                                  "--json", "--quiet"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto png = report::ReadPngInfo(tmp / "heat" / "heatmap_body_normal.png");
  EXPECT_TRUE(png.valid);
  EXPECT_EQ(png.width, 8 * 82 + 2);
  EXPECT_TRUE(fs::exists(tmp / "heat" / "heatmaps.h5"));
  EXPECT_FALSE(fs::exists(tmp / "heat" / "heatmap_top_wrapping.png"));  // no instance

  r = RunApp("handpose-analyze", {"train-segmenter", data.string(), "--out", (tmp / "seg.yml").string(), "--frames",
                                  "4", "--trees", "10", "--json", "--quiet"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(nlohmann::json::parse(r.out)["training_frames"].get<int>(), 4);

  r = RunApp("handpose-analyze", {"prepare", data.string(), "--out", (tmp / "samples.h5").string(), "--image-size",
                                  "32", "--segmenter", (tmp / "seg.yml").string(), "--json", "--quiet"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["frames"].get<int>(), 240);
  const io::GraspSamples s = io::ReadGraspSamples(tmp / "samples.h5");
  EXPECT_EQ(s.size(), 240);
  EXPECT_TRUE(s.has_crops());
  EXPECT_EQ(s.image_width, 32);
  EXPECT_EQ(s.provenance.tool, "handpose-analyze prepare");
}

TEST(AnalyzeCli, ExitCodes) {
  testing::TempDir tmp;
  auto r = RunApp("handpose-analyze", {"gaze-lead", (tmp / "nope").string()});
  EXPECT_EQ(r.exit_code, 2) << r.err;
  r = RunApp("handpose-analyze", {"prepare", tmp.path().string(), "--out", (tmp / "x.h5").string(), "--bogus", "1"});
  EXPECT_EQ(r.exit_code, 2) << r.err;
  r = RunApp("handpose-analyze", {"gaze-lead", tmp.path().string(), "--method", "fast"});
  EXPECT_EQ(r.exit_code, 2) << r.err;
  // An empty folder: no recording inside -> a data error naming the folder.
  r = RunApp("handpose-analyze", {"prepare", tmp.path().string(), "--out", (tmp / "x.h5").string()});
  EXPECT_EQ(r.exit_code, 1) << r.err;
  EXPECT_NE(r.err.find("recording.toml"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(tmp / "x.h5"));
  r = RunApp("handpose-analyze", {"--help"});
  EXPECT_EQ(r.exit_code, 0);
  EXPECT_NE(r.out.find("gaze-lead"), std::string::npos);
}

// prepare-vr from a simulated VR recording's descriptor alone (the simulator's
// annotations carry rejected grasps, which must be left out).
TEST(AnalyzeCli, PrepareVrFromTheDescriptor) {
  testing::TempDir tmp;
  auto r = RunApp("handpose-synth", {"grasp", "--experiment", "vr", "--scale", "0.02", "--seed", "3", "--out",
                                     (tmp / "vr").string(), "--quiet"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  fs::path rec;
  for (const auto& e : fs::directory_iterator(tmp / "vr"))
    if (fs::exists(e.path() / "recording.toml") && (rec.empty() || e.path() < rec)) rec = e.path();
  ASSERT_FALSE(rec.empty());
  r = RunApp("handpose-analyze", {"prepare-vr", rec.string(), "--out", (tmp / "vr.h5").string(), "--json", "--quiet"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  const io::GraspSamples s = io::ReadGraspSamples(tmp / "vr.h5");
  EXPECT_TRUE(s.has_vr());
  EXPECT_EQ(j["rows"].get<std::int64_t>(), s.size());
  EXPECT_GT(j["grasp_rows"].get<std::int64_t>(), 0);
  EXPECT_EQ(s.trial_names.at(0), rec.filename().string());
  // The same rows as when every file is given as a flag.
  r = RunApp("handpose-analyze", {"prepare-vr", "--leap", (rec / "leap.json").string(), "--gaze3d",
                                  (rec / "gaze.csv").string(), "--annotations", (rec / "annotations.csv").string(),
                                  "--out", (tmp / "vr2.h5").string(), "--json", "--quiet"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(nlohmann::json::parse(r.out)["rows"], j["rows"]);
  // Neither a descriptor nor the files: a usage error naming what is missing.
  r = RunApp("handpose-analyze", {"prepare-vr", "--out", (tmp / "vr3.h5").string()});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("--leap"), std::string::npos) << r.err;
  // An image-recording descriptor is not a VR one (a configuration error, exit 2).
  testing::WriteText(tmp / "img.toml", "format = \"handpose.grasp_recording\"\n");
  r = RunApp("handpose-analyze", {"prepare-vr", (tmp / "img.toml").string(), "--out", (tmp / "vr4.h5").string()});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_FALSE(fs::exists(tmp / "vr4.h5"));
  EXPECT_NE(r.err.find("handpose.vr_grasp_recording"), std::string::npos) << r.err;
}

}  // namespace HANDPOSE_TEST_FILE_ID
}  // namespace
}  // namespace handpose::gaze
