// The gaze lead measured by lib/gaze on a simulated bottles recording (rendered video,
// Pupil export, annotations, boxes) against the simulator's truth file, which only this
// test reads: the onset of the look at the grasp site and the annotated touching frame.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "handpose/core/provenance.hpp"
#include "handpose/gaze/analysis.hpp"
#include "handpose/eyetracking/gaze.hpp"
#include "handpose/io/h5_file.hpp"
#include "handpose/synth/grasp.hpp"
#include "testing/testing.hpp"

namespace handpose::gaze {
namespace {
namespace HANDPOSE_TEST_FILE_ID {

namespace fs = std::filesystem;

struct TruthLeads {
  std::vector<double> lead_at_annotated_touch_s;
};

// truth lead at the annotated (frame-quantised) touching point, as the recording shows it.
TruthLeads ReadTruthLeads(const fs::path& truth, const fs::path& recording) {
  io::H5Reader r(truth, synth::kGraspTruthFormat, synth::kGraspTruthFormatVersion);
  const auto onset = r.ReadVector<double>("trials/fixation_onset_s");
  const auto touch_frame = r.ReadVector<std::int32_t>("trials/touch_frame");
  const double clock0 = r.ReadAttrDouble("/", "gaze_clock_offset_s");
  const auto ts = io::ReadPupilTimestamps(recording / "world_timestamps.npy");
  TruthLeads t;
  for (std::size_t i = 0; i < onset.size(); ++i)
    t.lead_at_annotated_touch_s.push_back(ts.at(static_cast<std::size_t>(touch_frame[i])) - (onset[i] + clock0));
  return t;
}

TEST(GazeLeadOnSimulatedBottles, DwellOnsetWithinOneFrameOfTheTruth) {
  testing::TempDir dir;
  synth::GraspOptions o;
  o.experiment = synth::GraspExperiment::kBottles;
  o.scale = 0.05;  // one set of the 5 grasps per subject: 25 grasps over 5 recordings
  o.seed = 7;
  o.frame_width_px = 96;
  o.frame_height_px = 72;
  const auto result = synth::SimulateGrasp(o, dir / "b", Provenance{});
  const double frame = 1.0 / 24;
  int compared = 0, within = 0;
  double sum_measured = 0, sum_truth = 0;
  for (const auto& summary : result.recordings) {
    const fs::path rec_dir = dir / "b" / summary.name;
    const GraspRecording rec = LoadGraspRecording(ReadGraspRecordingDescriptor(rec_dir / "recording.toml"));
    const auto leads = MeasureGazeLeads(rec);  // defaults: dwell onset
    const TruthLeads truth = ReadTruthLeads(dir / "b" / "truth" / (summary.name + ".h5"), rec_dir);
    ASSERT_EQ(leads.size(), truth.lead_at_annotated_touch_s.size()) << summary.name;
    for (std::size_t i = 0; i < leads.size(); ++i) {
      ASSERT_TRUE(leads[i].found) << summary.name << " grasp " << i;
      EXPECT_FALSE(leads[i].censored) << summary.name << " grasp " << i;
      const double err = leads[i].lead_s - truth.lead_at_annotated_touch_s[i];
      EXPECT_LE(std::abs(err), frame) << summary.name << " grasp " << i << " (" << leads[i].grasp << ")";
      within += std::abs(err) <= frame;
      sum_measured += leads[i].lead_s;
      sum_truth += truth.lead_at_annotated_touch_s[i];
      ++compared;
    }
  }
  ASSERT_EQ(compared, 25);
  std::printf("dwell onset: %d/%d within one frame; mean lead %.3f s (truth %.3f s)\n", within, compared,
              sum_measured / compared, sum_truth / compared);
}

}  // namespace HANDPOSE_TEST_FILE_ID
}  // namespace
}  // namespace handpose::gaze
