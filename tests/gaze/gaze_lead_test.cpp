// The gaze lead (first fixation on the target -> touching point, thesis §5.1) is
// recovered within one video frame from a recording whose gaze script fixes the
// landing times; the script is known to the test only.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "handpose/core/error.hpp"
#include "handpose/gaze/analysis.hpp"
#include "synthetic_recording.hpp"

namespace handpose::gaze {
namespace {
namespace HANDPOSE_TEST_FILE_ID {

using test::GazeTarget;

constexpr double kSaccade = 0.04;
struct Scenario {
  std::vector<GazeTarget> gaze;
  std::vector<test::AnnotationSpec> grasps;
  std::vector<double> truth_lead;  // NaN: never looks at the object
};

Scenario MakeScenario() {
  Scenario s;
  const double home_x = 0.15, home_y = 0.85;
  // Object box (70,30,24,50) in a 160x120 frame: x 0.44..0.59, y 0.25..0.67.
  const double land1 = 3.0 - 0.726, land2 = 7.5 - 0.56;
  s.gaze = {{0, home_x, home_y},
            {land1 - kSaccade, 0.52, 0.50},   // body of the object
            {4.2, home_x, home_y},
            {6.6, 0.80, 0.30},                // a look elsewhere first
            {land2 - kSaccade, 0.52, 0.30},   // neck
            {8.7, home_x, home_y}};
  s.grasps = {{"body_normal", 2.0, 3.0, 4.5}, {"neck_normal", 6.5, 7.5, 9.0}, {"top_precision", 10.0, 10.8, 11.5}};
  s.truth_lead = {0.726, 0.56, NAN};
  return s;
}

struct LeadMode {
  LeadOnset onset;
  FixationMethod method;
  std::string name;
};

class GazeLeadTest : public ::testing::TestWithParam<LeadMode> {};

TEST_P(GazeLeadTest, RecoversScriptedLeadWithinOneFrame) {
  testing::TempDir tmp;
  const Scenario sc = MakeScenario();
  test::SceneSpec scene;
  scene.num_frames = 12 * 24;
  const auto built = test::BuildRecording(tmp / "rec", scene, test::ScriptGaze(sc.gaze, 12.0), sc.grasps, "s1_o1",
                                          [](int) { return true; }, false);
  const GraspRecording rec = LoadGraspRecording(ReadGraspRecordingDescriptor(built.descriptor));
  GazeLeadOptions o;
  o.onset = GetParam().onset;
  o.fixations.method = GetParam().method;
  const auto leads = MeasureGazeLeads(rec, o);
  ASSERT_EQ(leads.size(), 3u);
  const double frame = 1.0 / 24;
  double sum = 0;
  for (std::size_t i = 0; i < 2; ++i) {
    ASSERT_TRUE(leads[i].found) << i;
    EXPECT_FALSE(leads[i].censored);
    EXPECT_NEAR(leads[i].lead_s, sc.truth_lead[i], frame) << "grasp " << i << " (" << GetParam().name << ")";
    // A detected fixation can only start at or after the scripted landing; the dwell may
    // start one 60 Hz sample early, when the saccade's last sample falls inside the margin.
    const double early = o.onset == LeadOnset::kDwell ? 1.0 / 60 : 0.0;
    EXPECT_LE(leads[i].lead_s, sc.truth_lead[i] + early + 1e-9);
    sum += leads[i].lead_s;
    std::printf("%s grasp %zu: lead %.4f s (truth %.4f s)\n", GetParam().name.c_str(), i, leads[i].lead_s,
                sc.truth_lead[i]);
  }
  EXPECT_NEAR(sum / 2, (0.726 + 0.56) / 2, frame);
  EXPECT_FALSE(leads[2].found);
  EXPECT_TRUE(std::isnan(leads[2].lead_s));
  EXPECT_EQ(leads[0].grasp, "body_normal");
  EXPECT_EQ(leads[0].object, "bottle");
  EXPECT_NEAR(leads[1].touch_s, 7.5, 1e-9);
}

INSTANTIATE_TEST_SUITE_P(Modes, GazeLeadTest,
                         ::testing::Values(LeadMode{LeadOnset::kDwell, FixationMethod::kIdt, "dwell"},
                                           LeadMode{LeadOnset::kFixation, FixationMethod::kIvt, "fixation_ivt"},
                                           LeadMode{LeadOnset::kFixation, FixationMethod::kIdt, "fixation_idt"}),
                         [](const auto& info) { return info.param.name; });

TEST(GazeLead, OnsetNames) {
  EXPECT_EQ(ParseLeadOnset("dwell"), LeadOnset::kDwell);
  EXPECT_EQ(ToString(ParseLeadOnset("fixation")), "fixation");
  EXPECT_THROW(ParseLeadOnset("first"), ConfigError);
}

TEST(GazeLead, FixationAlreadyOnTargetIsCensored) {
  testing::TempDir tmp;
  test::SceneSpec scene;
  scene.num_frames = 6 * 24;
  // Gaze on the object from the start: the fixation begins before the search window.
  const auto built = test::BuildRecording(tmp / "rec", scene, test::ScriptGaze({{0, 0.52, 0.5}}, 6.0),
                                          {{"body_normal", 3.0, 4.0, 5.0}}, "s1_o1", [](int) { return true; }, false);
  const auto leads = MeasureGazeLeads(LoadGraspRecording(ReadGraspRecordingDescriptor(built.descriptor)));
  ASSERT_EQ(leads.size(), 1u);
  EXPECT_TRUE(leads[0].found);
  EXPECT_TRUE(leads[0].censored);
}

TEST(Heatmaps, GazeMassLandsWhereTheScriptLooks) {
  testing::TempDir tmp;
  const Scenario sc = MakeScenario();
  test::SceneSpec scene;
  scene.num_frames = 12 * 24;
  const auto built = test::BuildRecording(tmp / "rec", scene, test::ScriptGaze(sc.gaze, 12.0), sc.grasps, "s1_o1",
                                          [](int) { return true; }, false);
  const GraspRecording rec = LoadGraspRecording(ReadGraspRecordingDescriptor(built.descriptor));
  HeatmapOptions o;
  o.time_steps = 48;
  o.tile_width_px = 80;
  o.sigma_px = 2;
  const auto maps = AccumulateHeatmaps({rec}, rec.descriptor.class_names, o);
  ASSERT_EQ(maps.size(), 5u);
  const GraspHeatmap& body = maps[0];
  EXPECT_EQ(body.num_instances, 1);
  EXPECT_EQ(body.width_px, 80);
  EXPECT_EQ(body.height_px, 60);
  ASSERT_EQ(body.heat.size(), 48u);
  ASSERT_EQ(body.mean_frames.size(), 48u);
  // Grasp 1 spans 2.0..4.5 s; step s covers 2.0 + s*2.5/48. Step 0 (2.0-2.05 s): gaze
  // at home (0.15, 0.85) -> tile px (12, 51). Step 20 (3.04-3.09 s): on (0.52, 0.5) -> (41.6, 30).
  auto argmax = [&](const std::vector<float>& h) {
    const auto k = std::max_element(h.begin(), h.end()) - h.begin();
    return Eigen::Vector2d(static_cast<double>(k % 80), static_cast<double>(k / 80));
  };
  EXPECT_LE((argmax(body.heat[0]) - Eigen::Vector2d(12, 51)).norm(), 1.5);
  EXPECT_LE((argmax(body.heat[20]) - Eigen::Vector2d(41.6, 30)).norm(), 1.5);
  // Each step's heat integrates to ~1 (a unit mass per instance, minus what falls off the tile).
  double mass = 0;
  for (float v : body.heat[20]) mass += v;
  EXPECT_NEAR(mass, 1.0, 0.01);
  EXPECT_EQ(maps[3].num_instances, 0 + 1);  // top_precision has one instance too
  EXPECT_EQ(maps[4].num_instances, 0);
  const Image mosaic = RenderHeatmapMosaic(body, 8);
  EXPECT_EQ(mosaic.width_px, 8 * (80 + 2) + 2);
  EXPECT_EQ(mosaic.height_px, 6 * (60 + 2) + 2);
}

TEST(GazeLead, NeedsBoxes) {
  testing::TempDir tmp;
  test::SceneSpec scene;
  scene.num_frames = 48;
  const auto built = test::BuildRecording(tmp / "rec", scene, test::ScriptGaze({{0, 0.5, 0.5}}, 2.0),
                                          {{"body_normal", 0.5, 1.0, 1.5}}, "s1_o1", [](int) { return false; }, false);
  // A box file with a header and no box: the target object has no box anywhere.
  try {
    LoadGraspRecording(ReadGraspRecordingDescriptor(built.descriptor));
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("boxes.csv"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("line 2"), std::string::npos) << e.what();
  }
}

}  // namespace HANDPOSE_TEST_FILE_ID
}  // namespace
}  // namespace handpose::gaze
