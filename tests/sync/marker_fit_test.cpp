// Ceres fit of the hand model to markers: simulated markers against the true poses
// (placement offsets and noise unknown to the fit), and the real DFKI glove recording
// (Qualisys, 13 hand markers) through configs/markers/dfki-glove.toml.
#include <gtest/gtest.h>

#include <algorithm>

#include "handpose/core/error.hpp"
#include "handpose/core/units.hpp"
#include "handpose/mocap/mocap.hpp"
#include "handpose/kinematics/forward_kinematics.hpp"
#include "handpose/sync/marker_fit.hpp"
#include "handpose/sync/session_sync.hpp"
#include "sim_session.hpp"
#include "testing/testing.hpp"

namespace handpose::sync {
namespace {
namespace HANDPOSE_TEST_FILE_ID {

using handpose::testing::TempDir;

double Percentile(std::vector<double> v, double p) {
  std::sort(v.begin(), v.end());
  return v[static_cast<std::size_t>(p * static_cast<double>(v.size() - 1))];
}

TEST(MarkerFit, RecoversSimulatedPoses) {
  TempDir dir;
  test::SimOptions o;
  o.seed = 31;
  o.mocap_s = 12.0;
  o.model_outputs = false;
  const test::SimTruth truth = test::SimulateSession(o, dir.path());
  const io::MocapRecording rec = io::ReadMocap(dir / "mocap.c3d");
  const auto& model = test::Model();
  const MarkerMap map = MarkerMapFromModel(model, rec.marker_labels, {});
  ASSERT_EQ(map.entries.size(), 23u);
  MarkerFitOptions fo;
  fo.calibration_first = 0;
  fo.calibration_span = 600;
  fo.calibration_frames = 12;
  const MarkerFitResult fit = FitMarkers(model, rec, map, fo, 600, 240);
  EXPECT_GE(fit.fitted_frames, 235);
  kinematics::HandModelData a(model), b(model);
  std::vector<double> tip_mm, rms;
  for (int i = 600; i < 840; ++i) {
    if (fit.poses[static_cast<std::size_t>(i)].size() == 0) continue;
    kinematics::ForwardKinematics(model, fit.poses[static_cast<std::size_t>(i)], &a);
    kinematics::ForwardKinematics(model, truth.mocap_pose_m[static_cast<std::size_t>(i)], &b);
    const Eigen::RowVector3d w = fit.poses[static_cast<std::size_t>(i)].head<3>().transpose();
    const Eigen::Matrix<double, 5, 3> tips = (fit.scale * (a.fingertip_world.rowwise() - w)).rowwise() + w;
    for (int f = 0; f < 5; ++f) tip_mm.push_back((tips.row(f) - b.fingertip_world.row(f)).norm() * 10);
    rms.push_back(fit.rms_mm[i]);
  }
  std::printf("simulated markers: scale %.4f, calibration RMS %.2f mm, per-frame RMS median %.2f mm, "
              "fingertip error median %.2f mm p95 %.2f mm\n",
              fit.scale, fit.calibration_rms_mm, Percentile(rms, 0.5), Percentile(tip_mm, 0.5), Percentile(tip_mm, 0.95));
  EXPECT_NEAR(fit.scale, 1.0, 0.03);
  EXPECT_LT(Percentile(rms, 0.5), 1.5);      // noise 0.4 mm per axis -> ~0.7 mm RMS
  // Placement offsets (sd 1.5 mm) are only partly identifiable: measured median 3.5 mm.
  EXPECT_LT(Percentile(tip_mm, 0.5), 5.0);
  EXPECT_LT(Percentile(tip_mm, 0.95), 10.0);
}

TEST(MarkerFit, InvisibleMarkersStayOutAndSparseFramesAreSkipped) {
  TempDir dir;
  test::SimOptions o;
  o.seed = 32;
  o.mocap_s = 8.0;
  o.model_outputs = false;
  test::SimulateSession(o, dir.path());
  io::MocapRecording rec = io::ReadMocap(dir / "mocap.c3d");
  const auto& model = test::Model();
  const MarkerMap map = MarkerMapFromModel(model, rec.marker_labels, {});
  MarkerFitOptions fo;
  fo.calibrate = false;
  // Frame 100: everything but 4 markers hidden -> not fitted. Frame 200: the fingertip
  // markers hidden -> fitted from the others, residual over the visible ones only.
  for (int m = 4; m < rec.num_markers(); ++m) {
    rec.visible(100, m) = false;
    rec.positions_mm[100].col(m).setConstant(std::nan(""));
  }
  for (const char* tip : {"thumb_tip", "index_tip", "middle_tip", "ring_tip", "little_tip"}) {
    const int m = *rec.MarkerIndex(tip);
    rec.visible(200, m) = false;
    rec.positions_mm[200].col(m).setConstant(std::nan(""));
  }
  const MarkerFitResult fit = FitMarkers(model, rec, map, fo, 90, 120);
  EXPECT_EQ(fit.poses[100].size(), 0);
  EXPECT_EQ(fit.markers_used[100], 4);
  ASSERT_EQ(fit.poses[200].size(), model.num_dofs());
  int visible = 0;
  for (int m = 0; m < rec.num_markers(); ++m) visible += rec.visible(200, m);
  EXPECT_LE(visible, 18);
  EXPECT_EQ(fit.markers_used[200], visible);
  EXPECT_TRUE(std::isfinite(fit.rms_mm[200]));
  EXPECT_LT(fit.rms_mm[200], 3.0);
}

TEST(MarkerFit, MarkersOnlySessionSynchronizes) {
  TempDir dir;
  test::SimOptions o;
  o.seed = 33;
  o.mocap_s = 16.0;
  o.model_outputs = false;
  o.offset_s = 1.234;
  o.sync_toml = "";
  const test::SimTruth truth = test::SimulateSession(o, dir.path());
  std::string toml = handpose::testing::ReadText(dir / "session.toml");
  toml.replace(toml.find("min_overlap_s = 10.0"), 20, "min_overlap_s = 4.0");
  handpose::testing::WriteText(dir / "session.toml", toml);
  SyncOptions so;
  so.marker_fit.calibration_span = 1200;
  so.marker_fit.calibration_frames = 12;
  const SyncResult r = SynchronizeSession(ReadSessionDescriptor(dir.path()), so);
  std::printf("markers only: offset err %.3f ms, margin %.3f, mismatch %.4f, threshold %.2f mm, tablet rms %.2f mm, agreement %.4f, "
              "plane inliers %d rms %.2f mm\n", (r.clock.offset_s - truth.offset_s) * 1000, r.clock.global.margin, r.clock.mismatch_minimum,
              r.contact_threshold_mm, r.tablet_fit_rms_mm, r.labels.agreement, r.plane.inliers, r.plane.rms_mm);
  EXPECT_EQ(r.pose_source, "markers");
  // 16 s hold only ~10 tap episodes and marker-fitted fingertips carry per-finger
  // biases of a few mm: measured -6 ms here (the long model-output sessions: < 1 ms).
  EXPECT_NEAR(r.clock.offset_s, truth.offset_s, 0.010);
  EXPECT_GE(r.labels.agreement, 0.99);
  int right = 0, total = 0;
  std::size_t k = 0;
  for (std::size_t i = 0; i < r.touch_time_s.size(); ++i) {
    while (truth.touch_time_s[k] < r.touch_time_s[i] - 1e-4) ++k;
    for (const auto& [id, finger] : truth.finger_of[k]) {
      ++total;
      right += r.contact_id(static_cast<Eigen::Index>(i), finger) == id;
    }
  }
  EXPECT_GE(static_cast<double>(right) / total, 0.99);
}

TEST(MarkerFit, MocapWithoutFingertipsOrModelOutputsIsRefused) {
  TempDir dir;
  test::SimOptions o;
  o.seed = 34;
  o.mocap_s = 20.0;
  o.model_outputs = false;
  test::SimulateSession(o, dir.path());
  // Keep only the palm cluster: no fingertip can be placed.
  const io::MocapRecording full = io::ReadMocap(dir / "mocap.c3d");
  const std::vector<std::string> palm = {"wrist_radial", "wrist_ulnar", "hand_back", "index_knuckle", "middle_knuckle"};
  io::MocapRecording rec = io::MakeEmptyRecording(full.num_frames(), palm, full.rate_hz);
  for (int i = 0; i < full.num_frames(); ++i)
    for (std::size_t m = 0; m < palm.size(); ++m) {
      const int c = *full.MarkerIndex(palm[m]);
      rec.positions_mm[static_cast<std::size_t>(i)].col(static_cast<Eigen::Index>(m)) = full.positions_mm[static_cast<std::size_t>(i)].col(c);
      rec.visible(i, static_cast<Eigen::Index>(m)) = full.visible(i, c);
      rec.residual_mm(i, static_cast<Eigen::Index>(m)) = full.residual_mm(i, c);
    }
  io::WriteC3d(dir / "mocap.c3d", rec);
  try {
    SynchronizeSession(ReadSessionDescriptor(dir.path()), SyncOptions{});
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("fingertip"), std::string::npos) << e.what();
  }
}

// The real glove recording: 13 hand markers (8 % of thumb_tip samples missing) at 100 Hz.
TEST(MarkerFit, FitsTheDfkiGloveRecording) {
  HANDPOSE_REQUIRE_FIXTURES();
  const io::MocapRecording rec = io::ReadMocap(handpose::testing::FixturesDir() / "hand-skeleton/hand_embodiment_recording.tsv");
  const auto& model = test::Model();
  const MarkerMap map = ReadMarkerMap(handpose::testing::SourceDir() / "configs/markers/dfki-glove.toml", model);
  ASSERT_EQ(map.entries.size(), 13u);
  MarkerFitOptions fo;
  fo.calibration_first = 0;
  fo.calibration_span = 3000;
  fo.calibration_frames = 20;
  fo.min_markers = 8;
  const MarkerFitResult fit = FitMarkers(model, rec, map, fo, 1000, 300);
  std::vector<double> rms;
  double max_jump_mm = 0;
  kinematics::HandModelData a(model), b(model);
  for (int i = 1000; i < 1300; ++i) {
    if (!std::isfinite(fit.rms_mm[i])) continue;
    rms.push_back(fit.rms_mm[i]);
    if (i > 1000 && fit.poses[static_cast<std::size_t>(i - 1)].size() > 0) {
      kinematics::ForwardKinematics(model, fit.poses[static_cast<std::size_t>(i)], &a);
      kinematics::ForwardKinematics(model, fit.poses[static_cast<std::size_t>(i - 1)], &b);
      max_jump_mm = std::max(max_jump_mm, (a.fingertip_world - b.fingertip_world).rowwise().norm().maxCoeff() * 10);
    }
  }
  std::printf("glove: bone scale %.3f, calibration RMS %.2f mm, %d of 300 frames fitted, per-frame RMS median %.2f mm "
              "p95 %.2f mm, largest fingertip step between frames %.1f mm\n",
              fit.scale, fit.calibration_rms_mm, fit.fitted_frames, Percentile(rms, 0.5), Percentile(rms, 0.95), max_jump_mm);
  EXPECT_GE(fit.fitted_frames, 295);
  EXPECT_GT(fit.scale, 0.8);
  EXPECT_LT(fit.scale, 1.25);
  EXPECT_LT(Percentile(rms, 0.5), 6.0);
  EXPECT_LT(Percentile(rms, 0.95), 10.0);
  EXPECT_LT(max_jump_mm, 30.0);  // 100 Hz: no frame-to-frame flips of the solution
}

}  // namespace HANDPOSE_TEST_FILE_ID
}  // namespace
}  // namespace handpose::sync
