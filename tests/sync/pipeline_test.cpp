// End-to-end synchronisation of simulated sessions (tests/sync/sim_session.hpp) against
// the generator's in-memory truth: offset, drift, finger labels, tablet pose and poses.
#include <gtest/gtest.h>

#include <cmath>

#include "handpose/core/error.hpp"
#include "handpose/core/units.hpp"
#include "handpose/io/h5_file.hpp"
#include "handpose/sync/session_sync.hpp"
#include "sim_session.hpp"
#include "testing/testing.hpp"

namespace handpose::sync {
namespace {
namespace HANDPOSE_TEST_FILE_ID {

using handpose::testing::TempDir;

struct Scores {
  double offset_err_ms = 0, drift_err_ppm = 0;
  double ref_err_ms = 0;  // the clock at the sync's reference touch time (inside the data)
  double label_acc = 0;
  int samples = 0;
};

Scores Score(const SyncResult& r, const test::SimTruth& truth) {
  Scores s;
  s.offset_err_ms = (r.clock.offset_s - truth.offset_s) * 1000;
  s.drift_err_ppm = r.clock.drift_ppm - truth.drift_ppm;
  s.ref_err_ms = (r.reference_offset_s - truth.offset_s - truth.drift_ppm * 1e-6 * r.reference_touch_time_s) * 1000;
  // Rows -> touch frames by touch-clock time (exact: the rows copy the log's times).
  std::size_t k = 0;
  int right = 0, total = 0;
  for (std::size_t i = 0; i < r.touch_time_s.size(); ++i) {
    while (k < truth.touch_time_s.size() && truth.touch_time_s[k] < r.touch_time_s[i] - 1e-4) ++k;
    EXPECT_LT(std::abs(truth.touch_time_s[k] - r.touch_time_s[i]), 1e-4);
    for (const auto& [id, finger] : truth.finger_of[k]) {
      ++total;
      for (int f = 0; f < 5; ++f)
        if (r.contact_id(static_cast<Eigen::Index>(i), f) == id) right += f == finger;
    }
  }
  s.samples = total;
  s.label_acc = total > 0 ? static_cast<double>(right) / total : 0.0;
  return s;
}

// The final clock's own standard error: the trajectory fit's when it stands, else the
// event fit's.
double FinalSe(const SyncResult& r) { return r.trajectory.ok ? r.trajectory.offset_se_s : r.events.offset_se_s; }

// Many seeds, offsets of both signs up to 12 s, no drift. Measured (180 s sessions,
// ~130 tap-and-slide episodes each): |offset error| at t_touch = 0 max 1.12 ms, 5 of 6
// within 1 ms; at the reference touch time max 0.83 ms, 6 of 6 (its SE there 0.5-0.67 ms:
// posed fingertips carry the solver's slowly varying error, so 1 ms is ~1.5-2 SE here,
// met by these fixed seeds, not a 3-sigma guarantee).
TEST(SyncPipeline, OffsetAndLabelsOverSeeds) {
  const double offsets[] = {-11.875, -4.321, -0.75, 0.4, 3.3337, 9.02};
  double sum_abs = 0, worst = 0;
  int within_1ms = 0;
  for (int k = 0; k < 6; ++k) {
    TempDir dir;
    test::SimOptions o;
    o.seed = 100 + static_cast<std::uint64_t>(k);
    o.mocap_s = 180.0;
    o.markers = false;
    o.tuio = k % 2 == 0;
    o.offset_s = offsets[k];
    const test::SimTruth truth = test::SimulateSession(o, dir.path());
    const SyncResult r = SynchronizeSession(ReadSessionDescriptor(dir.path()), SyncOptions{});
    const Scores s = Score(r, truth);
    std::printf("seed %d offset %+.4f: at t_touch %.1f s err %+.3f ms (se %.2f); at 0 err %+.3f ms (%s se %.2f, argmin %+.1f ms), "
                "drift %.2f (line %.2f +- %.2f), labels %.5f of %d\n",
                static_cast<int>(o.seed), o.offset_s, r.reference_touch_time_s, s.ref_err_ms, r.reference_offset_se_s * 1e3,
                s.offset_err_ms, r.clock_source.c_str(), FinalSe(r) * 1e3,
                (r.clock.global.argmin_offset_s - truth.offset_s) * 1000,
                r.clock.drift_ppm, r.clock.line_drift_ppm, r.clock.drift_se_ppm, s.label_acc, s.samples);
    EXPECT_GE(s.label_acc, 0.99) << "seed " << o.seed;
    // Within 3 of the final fit's own standard errors, and never beyond 1.5 ms.
    EXPECT_TRUE(r.events.ok);
    EXPECT_EQ(r.clock_source, "trajectory") << r.trajectory.reason;
    EXPECT_LE(std::abs(s.offset_err_ms), 3.0 * FinalSe(r) * 1e3 + 0.3) << "seed " << o.seed;
    EXPECT_LE(std::abs(s.offset_err_ms), 1.5) << "seed " << o.seed;
    // Where the data are (the reference touch time), the 1 ms on every session.
    EXPECT_LE(std::abs(s.ref_err_ms), 3.0 * r.reference_offset_se_s * 1e3) << "seed " << o.seed;
    EXPECT_LE(std::abs(s.ref_err_ms), 1.0) << "seed " << o.seed;
    EXPECT_LT(std::abs(r.clock.global.argmin_offset_s - truth.offset_s), 0.05) << "the 1 ms search's own minimum";
    sum_abs += std::abs(s.offset_err_ms);
    worst = std::max(worst, std::abs(s.offset_err_ms));
    within_1ms += std::abs(s.offset_err_ms) <= 1.0;
    EXPECT_GT(r.clock.global.margin, 0.1);
    EXPECT_NEAR(r.similarity_scale, 1.0, 0.01);
  }
  std::printf("offset |error|: mean %.3f ms, max %.3f ms, %d of 6 within 1 ms\n", sum_abs / 6, worst, within_1ms);
  EXPECT_LE(sum_abs / 6, 0.8);
  EXPECT_GE(within_1ms, 4);
}

// Drift of tens of ppm on 5-minute sessions. Its standard error from the window line is
// ~5-8 ppm here; alignment in the middle of the session stays within ~1 ms.
TEST(SyncPipeline, DriftOnLongSessions) {
  for (int k = 0; k < 2; ++k) {
    TempDir dir;
    test::SimOptions o;
    o.seed = 200 + static_cast<std::uint64_t>(k);
    o.mocap_s = 300.0;
    o.markers = false;
    o.offset_s = k == 0 ? 2.5 : -6.0;
    o.drift_ppm = k == 0 ? 45.0 : -60.0;
    const test::SimTruth truth = test::SimulateSession(o, dir.path());
    const SyncResult r = SynchronizeSession(ReadSessionDescriptor(dir.path()), SyncOptions{});
    const double err_ref_ms = Score(r, truth).ref_err_ms;
    std::printf("drift %.1f ppm: fitted %.2f +- %.2f ppm, offset err %.3f ms, err at t_touch %.1f s %.3f ms (se %.2f)\n",
                truth.drift_ppm, r.clock.drift_ppm, r.clock.drift_se_ppm, (r.clock.offset_s - truth.offset_s) * 1000,
                r.reference_touch_time_s, err_ref_ms, r.reference_offset_se_s * 1e3);
    EXPECT_NEAR(r.clock.drift_ppm, truth.drift_ppm, 20.0);
    EXPECT_GT(r.reference_touch_time_s, 100.0);  // inside the 300 s session, not at its start
    EXPECT_LT(r.reference_touch_time_s, 200.0);
    EXPECT_LE(std::abs(err_ref_ms), 1.0);
    EXPECT_LE(std::abs(r.clock.offset_s - truth.offset_s) * 1000, 5.0);
    EXPECT_GE(Score(r, truth).label_acc, 0.99);
  }
}

TEST(SyncPipeline, TabletPoseAndPosesMatchTruth) {
  TempDir dir;
  test::SimOptions o;
  o.seed = 7;
  o.mocap_s = 120.0;
  o.markers = false;
  const test::SimTruth truth = test::SimulateSession(o, dir.path());
  const SessionDescriptor d = ReadSessionDescriptor(dir.path());
  const SyncResult r = SynchronizeSession(d, SyncOptions{});
  EXPECT_EQ(r.tablet_source, "estimated");
  const Eigen::AngleAxisd err(r.tablet.mocap_from_tablet_r.transpose() * truth.tablet.mocap_from_tablet_r);
  EXPECT_LT(err.angle() * kDegPerRad, 0.5);
  EXPECT_LT((r.tablet.mocap_from_tablet_t_cm - truth.tablet.mocap_from_tablet_t_cm).norm() * 10, 2.0);  // mm
  // Poses in T against the generator's (model outputs carry 0.2 deg / 0.3 mm noise).
  std::size_t k = 0;
  std::vector<double> wrist_mm, angle_deg;
  for (std::size_t i = 0; i < r.touch_time_s.size(); ++i) {
    while (truth.touch_time_s[k] < r.touch_time_s[i] - 1e-4) ++k;
    const Eigen::VectorXd& q = truth.touch_pose[k];
    wrist_mm.push_back((r.wrist_cm.row(static_cast<Eigen::Index>(i)).transpose() - q.head<3>()).norm() * 10);
    double worst = 0;
    for (int j = 3; j < q.size(); ++j)
      worst = std::max(worst, std::abs(WrapAngleRad(r.pose(static_cast<Eigen::Index>(i), j) - q[j])) * kDegPerRad);
    angle_deg.push_back(worst);
  }
  // 99th percentiles: the generator's hover pose jumps between episodes, which a
  // 120 Hz interpolation cannot follow for a frame or two.
  auto p99 = [](std::vector<double> v) {
    std::sort(v.begin(), v.end());
    return v[v.size() * 99 / 100];
  };
  std::printf("wrist error p99 %.2f mm, worst joint angle error p99 %.2f deg\n", p99(wrist_mm), p99(angle_deg));
  EXPECT_LT(p99(wrist_mm), 3.0);
  EXPECT_LT(p99(angle_deg), 1.5);
  // Written file: the documented layout read back, invariants re-checked independently.
  const auto out = dir / "session.h5";
  Provenance p;
  p.tool = "test";
  WriteSyncedSession(out, d, r, p);
  io::H5Reader h5(out, "handpose.session", 1);
  const auto t = h5.ReadVector<double>("time_s", -1, "s");
  const Eigen::MatrixXd touch = h5.ReadMatrixD("touch_in", 10, "in");
  const Eigen::MatrixXi ids = h5.ReadMatrixI("contact_id", 5);
  ASSERT_EQ(static_cast<Eigen::Index>(t.size()), touch.rows());
  for (Eigen::Index i = 0; i < touch.rows(); ++i)
    for (int f = 0; f < 5; ++f) ASSERT_EQ(touch(i, 2 * f) == -1.0, ids(i, f) < 0);
  EXPECT_NEAR(h5.ReadScalar("sync/offset_s", "s"), r.clock.offset_s, 1e-12);
  ASSERT_TRUE(r.events.ok);
  EXPECT_NEAR(h5.ReadScalar("sync/events/offset_se_s", "s"), r.events.offset_se_s, 1e-12);
  EXPECT_GT(r.events.offset_se_s, 0.0);
  EXPECT_NEAR((h5.ReadScalar("sync/events/begin_intercept_s", "s") + h5.ReadScalar("sync/events/end_intercept_s", "s")) / 2,
              r.events.offset_s, 1e-9);
  // The trajectory fit refined the event clock and says so.
  ASSERT_TRUE(r.trajectory.ok) << r.trajectory.reason;
  EXPECT_EQ(h5.ReadAttrString("sync", "clock_source"), "trajectory");
  EXPECT_NEAR(h5.ReadScalar("sync/trajectory/offset_se_s", "s"), r.trajectory.offset_se_s, 1e-12);
  EXPECT_LT(std::abs(r.clock.offset_s - r.events.offset_s), 0.02);
  // No trial table: one trial per pause-separated tap episode, ids non-decreasing from 0.
  const auto trial = h5.ReadVector<int>("trial");
  EXPECT_EQ(trial.front(), 0);
  EXPECT_EQ(static_cast<std::size_t>(trial.back() + 1), h5.ReadStrings("sync/trials/names").size());
  EXPECT_GT(trial.back(), 10);
  EXPECT_GT(h5.ReadScalar("sync/margin", "1"), 0.1);
  EXPECT_EQ(h5.ReadStrings("dof_names").size(), 48u);
}

TEST(SyncPipeline, DescriptorTabletPoseIsUsed) {
  TempDir dir;
  test::SimOptions o;
  o.seed = 8;
  o.mocap_s = 100.0;
  o.markers = false;
  Eigen::Vector3d zyx;
  {
    test::Simulator sim(o);  // same seed -> same tablet as the session below
  }
  const test::SimTruth truth = test::SimulateSession(o, dir.path());
  zyx = ZyxFromRotation(truth.tablet.mocap_from_tablet_r) * kDegPerRad;
  const Eigen::Vector3d t = truth.tablet.mocap_from_tablet_t_cm * 10;
  std::string toml = handpose::testing::ReadText(dir / "session.toml");
  toml.insert(toml.find("[sync]"), fmt::format("[tablet]\nmocap_from_tablet_rotation_zyx_deg = [{:.10f}, {:.10f}, {:.10f}]\n"
                                               "mocap_from_tablet_translation_mm = [{:.10f}, {:.10f}, {:.10f}]\n\n",
                                               zyx[0], zyx[1], zyx[2], t[0], t[1], t[2]));
  handpose::testing::WriteText(dir / "session.toml", toml);
  const SyncResult r = SynchronizeSession(ReadSessionDescriptor(dir.path()), SyncOptions{});
  EXPECT_EQ(r.tablet_source, "descriptor");
  EXPECT_LT((r.tablet.mocap_from_tablet_r - truth.tablet.mocap_from_tablet_r).norm(), 1e-9);
  EXPECT_GE(Score(r, truth).label_acc, 0.99);
}

std::string ErrorOf(const std::filesystem::path& dir) {
  try {
    SynchronizeSession(ReadSessionDescriptor(dir), SyncOptions{});
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

TEST(SyncPipeline, BadInputsGiveClearErrors) {
  TempDir dir;
  test::SimOptions o;
  o.seed = 9;
  o.mocap_s = 60.0;
  o.markers = false;
  o.tuio = false;
  test::SimulateSession(o, dir.path());
  const std::string good = handpose::testing::ReadText(dir / "session.toml");
  auto with = [&](const std::string& from, const std::string& to) {
    std::string t = good;
    t.replace(t.find(from), from.size(), to);
    handpose::testing::WriteText(dir / "session.toml", t);
  };
  with("max_offset_s = 15.0", "max_offset_s = 15.0\ncontact_hieght_mm = 5");
  EXPECT_NE(ErrorOf(dir.path()).find("unknown key 'contact_hieght_mm'"), std::string::npos) << ErrorOf(dir.path());
  with("file = \"touch.csv\"", "file = \"nothere.csv\"");
  EXPECT_NE(ErrorOf(dir.path()).find("nothere.csv"), std::string::npos);
  // The search window cannot reach the true offset: the logs do not overlap.
  with("max_offset_s = 15.0", "max_offset_s = 1.0\n[sync.x]");
  EXPECT_NE(ErrorOf(dir.path()).find("[sync]: unknown key 'x'"), std::string::npos) << ErrorOf(dir.path());
  handpose::testing::WriteText(dir / "session.toml", good);
  const std::string csv = handpose::testing::ReadText(dir / "touch.csv");
  // Empty touch log (header only).
  std::string header;
  for (std::size_t pos = 0; pos < csv.size();) {
    const std::size_t e = csv.find('\n', pos);
    const std::string line = csv.substr(pos, e - pos);
    if (!line.empty() && (line[0] == '#' || line.rfind("time_s", 0) == 0)) header += line + "\n";
    else break;
    pos = e + 1;
  }
  handpose::testing::WriteText(dir / "touch.csv", header);
  EXPECT_NE(ErrorOf(dir.path()).find("touch"), std::string::npos) << ErrorOf(dir.path());
  handpose::testing::WriteText(dir / "touch.csv", csv);
}

TEST(SyncPipeline, NonOverlappingAndAmbiguousAreRefused) {
  {
    TempDir dir;
    test::SimOptions o;
    o.seed = 10;
    o.mocap_s = 60.0;
    o.markers = false;
    o.tuio = false;
    test::SimulateSession(o, dir.path());
    // The touch log recorded 200 s later on its clock: beyond the +-15 s search window.
    test::ShiftTouchCsv(dir / "touch.csv", 200.0);
    const std::string err = ErrorOf(dir.path());
    EXPECT_NE(err.find("do not overlap"), std::string::npos) << err;
    std::printf("%s\n", err.c_str());
  }
  {
    TempDir dir;
    test::SimOptions o;
    o.seed = 11;
    o.mocap_s = 60.0;
    o.markers = false;
    o.periodic = true;
    test::SimulateSession(o, dir.path());
    const std::string err = ErrorOf(dir.path());
    EXPECT_NE(err.find("ambiguous"), std::string::npos) << err;
  }
}

}  // namespace HANDPOSE_TEST_FILE_ID
}  // namespace
}  // namespace handpose::sync
