// handpose-synth estimation -> handpose-sync, scored against the simulator's truth file
// (DIR/truth/<session>.h5, read only here): the clock where the data are (at the fit's
// reference touch time) and at t_touch = 0, the finger of every touch sample, trials.
// Each session's Cramer-Rao bound on the clock is computed here from the truth (true
// fingertip velocities, the simulated noise levels), independently of the method: it
// says where 1 ms can hold (docs/sync.md, "Where the clock is scored"). Sessions at the
// README main job's scale (0.25), offsets of several seconds of both signs (forced with
// --offset), the simulator's random drift (10-80 ppm, either sign); seeds not used while
// developing the method.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <map>
#include <tuple>

#include <Eigen/Dense>

#include <fmt/format.h>

#include "handpose/core/units.hpp"
#include "handpose/io/h5_file.hpp"
#include "handpose/synth/estimation.hpp"
#include "handpose/sync/session_sync.hpp"
#include "testing/testing.hpp"

namespace handpose::sync {
namespace {
namespace HANDPOSE_TEST_FILE_ID {

using handpose::testing::ReadText;
using handpose::testing::TempDir;

struct Score {
  double offset_err_ms = 0, se_ms = 0, drift_true = 0;  // at t_touch = 0
  double ref_err_ms = 0, ref_se_ms = 0;                 // at the reference touch time
  double crb_ref_ms = 0, crb0_ms = 0;                   // Cramer-Rao bounds there
  double label_acc = 0;
  int samples = 0, unwritten = 0;
};

// Cramer-Rao bound (ms) of the clock at touch times 0 and t_ref for the trajectory fit's
// model: per touch sample r = R s + t_f - P_f(offset + (1 + d) t), white noise per axis
// sigma^2 = touch^2 + 0.75 marker^2 (the cubic interpolation keeps ~3/4 of the marker
// noise variance), the drift prior N(0, 50 ppm); the fingertip velocity from the TRUE
// touch positions (central differences within a contact); the fit's sample rules (50 ms
// contact edges, fingertips faster than 30 cm/s left out). Independent of lib/sync.
std::pair<double, double> ClockBound(io::H5Reader& h5, double t_ref) {
  const auto frame_t = h5.ReadVector<double>("touch/time_s", -1, "s");
  const auto frame = h5.ReadVector<int>("touch/samples/frame");
  const auto id = h5.ReadVector<int>("touch/samples/contact_id");
  const auto finger = h5.ReadVector<int>("touch/samples/finger");
  const Eigen::MatrixXd xy = h5.ReadMatrixD("touch/samples/true_xy_in", 2) * kCmPerInch;
  const double touch_mm = h5.ReadScalar("touch/noise_sd_mm", "mm"), marker_mm = h5.ReadScalar("mocap/marker_noise_sd_mm", "mm");
  const double sigma_cm = std::sqrt(touch_mm * touch_mm + 0.75 * marker_mm * marker_mm) / 10.0;
  std::map<int, std::vector<std::size_t>> of_contact;
  for (std::size_t j = 0; j < id.size(); ++j) of_contact[id[j]].push_back(j);  // samples are in frame order
  constexpr int kNp = 3 + 2 * 5;  // offset, drift, rotation, one translation per finger
  Eigen::Matrix<double, kNp, kNp> info = Eigen::Matrix<double, kNp, kNp>::Zero();
  for (const auto& [c, js] : of_contact) {
    if (js.size() < 3) continue;
    const double begin = frame_t[static_cast<std::size_t>(frame[js.front()])], end = frame_t[static_cast<std::size_t>(frame[js.back()])];
    for (std::size_t k = 1; k + 1 < js.size(); ++k) {
      const std::size_t j = js[k], a = js[k - 1], b = js[k + 1];
      const double t = frame_t[static_cast<std::size_t>(frame[j])];
      if (t - begin < 0.05 || end - t < 0.05) continue;
      const double dt = frame_t[static_cast<std::size_t>(frame[b])] - frame_t[static_cast<std::size_t>(frame[a])];
      const Eigen::Vector2d v = (xy.row(static_cast<Eigen::Index>(b)) - xy.row(static_cast<Eigen::Index>(a))).transpose() / dt;
      if (v.norm() > 30.0) continue;
      Eigen::Matrix<double, 2, kNp> jac = Eigen::Matrix<double, 2, kNp>::Zero();
      jac.col(0) = -v;
      jac.col(1) = -v * 1e-6 * t;
      jac.col(2) = Eigen::Vector2d(-xy(static_cast<Eigen::Index>(j), 1), xy(static_cast<Eigen::Index>(j), 0));
      jac(0, 3 + 2 * finger[j]) = 1.0;
      jac(1, 4 + 2 * finger[j]) = 1.0;
      info += jac.transpose() * jac / (sigma_cm * sigma_cm);
    }
  }
  info(1, 1) += 1.0 / (50.0 * 50.0);
  for (int f = 0; f < 5; ++f)  // fingers without samples: their translation is not a parameter
    if (info(3 + 2 * f, 3 + 2 * f) == 0.0) info(3 + 2 * f, 3 + 2 * f) = info(4 + 2 * f, 4 + 2 * f) = 1.0;
  const Eigen::Matrix<double, kNp, kNp> cov = info.inverse();
  Eigen::Matrix<double, kNp, 1> e = Eigen::Matrix<double, kNp, 1>::Zero();
  e[0] = 1.0;
  e[1] = 1e-6 * t_ref;
  return {std::sqrt(cov(0, 0)) * 1e3, std::sqrt(e.dot(cov * e)) * 1e3};
}

Score ScoreAgainstTruth(const SyncResult& r, const std::filesystem::path& truth_file) {
  io::H5Reader h5(truth_file, synth::kTruthFormat, synth::kTruthFormatVersion);
  Score s;
  const double true_offset_s = h5.ReadScalar("clock/offset_s", "s");
  s.drift_true = h5.ReadScalar("clock/drift_ppm", "ppm");
  s.offset_err_ms = (r.clock.offset_s - true_offset_s) * 1e3;
  s.se_ms = r.trajectory.ok ? r.trajectory.offset_se_s * 1e3 : r.events.ok ? r.events.offset_se_s * 1e3 : 0.0;
  // Like with like: the true clock at the same touch-clock instant.
  const double t_ref = r.reference_touch_time_s;
  s.ref_err_ms = (r.reference_offset_s - (true_offset_s + s.drift_true * 1e-6 * t_ref)) * 1e3;
  s.ref_se_ms = r.reference_offset_se_s * 1e3;
  std::tie(s.crb0_ms, s.crb_ref_ms) = ClockBound(h5, t_ref);
  const auto frame_t = h5.ReadVector<double>("touch/time_s", -1, "s");
  const auto frame = h5.ReadVector<int>("touch/samples/frame");
  const auto id = h5.ReadVector<int>("touch/samples/contact_id");
  const auto finger = h5.ReadVector<int>("touch/samples/finger");
  // Written rows -> truth frames by touch-clock time (the rows keep the log's times).
  std::vector<int> row_of(frame_t.size(), -1);
  std::size_t k = 0;
  for (std::size_t i = 0; i < r.touch_time_s.size(); ++i) {
    while (k + 1 < frame_t.size() && frame_t[k + 1] <= r.touch_time_s[i] + 1e-4) ++k;
    if (std::abs(frame_t[k] - r.touch_time_s[i]) < 1e-4) row_of[k] = static_cast<int>(i);
  }
  int right = 0;
  for (std::size_t j = 0; j < frame.size(); ++j) {
    const int row = row_of[static_cast<std::size_t>(frame[j])];
    if (row < 0) {
      ++s.unwritten;  // outside the mocap recording
      continue;
    }
    ++s.samples;
    right += r.contact_id(row, finger[j]) == id[j];
  }
  s.label_acc = s.samples > 0 ? static_cast<double>(right) / s.samples : 0.0;
  return s;
}

// Seed 62's test session: few long holds, so a plane tilted through the contacts
// of some fingers and the hovering tips of others held more tips in the contact band
// than the screen; the fit chose it and the offset search refused the session as
// ambiguous (mismatch 0.68 at the true offset). The estimated plane must be the
// screen (angle to the truth's normal) and the clock right.
TEST(SyncAgainstSynthTruth, Seed62TestSessionFindsTheScreenPlane) {
  TempDir dir;
  synth::EstimationOptions o;
  o.seed = 62;
  o.scale = 0.25;
  o.offset_s = 4.5;
  Provenance p;
  p.tool = "test";
  synth::SimulateEstimation(o, dir.path(), p);
  const SyncResult r = SynchronizeSession(ReadSessionDescriptor(dir / "test"), SyncOptions{});
  io::H5Reader truth(dir / "truth" / "test.h5", synth::kTruthFormat, synth::kTruthFormatVersion);
  const Eigen::MatrixXd rot = truth.ReadMatrixD("tablet/mocap_from_tablet_rotation", 3);
  const Eigen::Vector3d n_true = rot.col(2).normalized();
  const Eigen::Vector3d n_est = r.tablet.mocap_from_tablet_r.col(2).normalized();
  const double angle_deg = std::acos(std::min(1.0, std::abs(n_true.dot(n_est)))) / kRadPerDeg;
  std::printf("seed 62 test: plane normal %.3f deg from the truth, mismatch %.4f, margin %.4f\n", angle_deg,
              r.clock.mismatch_minimum, r.clock.global.margin);
  EXPECT_LT(angle_deg, 1.0);
  EXPECT_LT(r.clock.mismatch_minimum, 0.2);
  const Score s = ScoreAgainstTruth(r, dir / "truth" / "test.h5");
  EXPECT_LE(std::abs(s.ref_err_ms), 3.0 * s.ref_se_ms);
}

TEST(SyncAgainstSynthTruth, MainJobScaleOverSeedsAndOffsets) {
  struct Case {
    std::uint64_t seed;
    double offset_s;
  };
  // Seed 62 (--offset 4.5) was refused until the tablet plane fit was fixed (its test
  // session: a plane tilted 10 degrees, mismatch 0.68 at the truth; docs/sync.md).
  const Case cases[] = {{61, -7.25}, {65, 4.5}, {63, -12.5}, {64, 16.0}, {62, 4.5}};
  double sum_abs_ref = 0;
  int n = 0, supported = 0;
  for (const Case& c : cases) {
    TempDir dir;
    synth::EstimationOptions o;
    o.seed = c.seed;
    o.scale = 0.25;
    o.offset_s = c.offset_s;
    Provenance p;
    p.tool = "test";
    synth::SimulateEstimation(o, dir.path(), p);
    for (const std::string session : {"train", "test"}) {
      const SyncResult r = SynchronizeSession(ReadSessionDescriptor(dir / session), SyncOptions{});
      const Score s = ScoreAgainstTruth(r, dir / "truth" / (session + ".h5"));
      std::printf("seed %d %s offset %+.3f s (drift %+.1f ppm): at t_touch %.1f s err %+.3f ms (se %.2f, bound %.2f ms); "
                  "at 0 err %+.3f ms (se %.2f, bound %.2f ms); drift %+.1f +- %.1f ppm, labels %.5f of %d (%d outside the mocap)\n",
                  static_cast<int>(c.seed), session.c_str(), c.offset_s, s.drift_true, r.reference_touch_time_s, s.ref_err_ms,
                  s.ref_se_ms, s.crb_ref_ms, s.offset_err_ms, s.se_ms, s.crb0_ms, r.clock.drift_ppm, r.clock.drift_se_ppm,
                  s.label_acc, s.samples, s.unwritten);
      const std::string what = fmt::format("seed {} {}", c.seed, session);
      EXPECT_TRUE(r.events.ok) << what;
      // Training sessions always have the trajectory clock; a short test session may fall
      // back to the event clock (fewer than 15 error clusters: seed 63's has 14).
      if (session == "train" || r.clock_source != "events") {
        EXPECT_EQ(r.clock_source, "trajectory") << what << ": " << r.trajectory.reason;
      }
      EXPECT_GE(s.label_acc, 0.99) << what;
      EXPECT_GT(s.samples, 1000);
      // The reported standard errors are honest: never below what the data can support
      // (an estimator cannot beat the bound; 10 % for the bound's approximations), not far
      // above it (the fit uses the information), and the errors stay within 3 of them.
      EXPECT_GE(s.ref_se_ms, 0.9 * s.crb_ref_ms) << what;
      if (r.clock_source == "trajectory") {  // the event fit uses far less of the information
        EXPECT_LE(s.ref_se_ms, 2.0 * s.crb_ref_ms) << what;
      }
      EXPECT_LE(std::abs(s.ref_err_ms), 3.0 * s.ref_se_ms) << what;
      EXPECT_LE(std::abs(s.offset_err_ms), 3.0 * s.se_ms) << what;
      // The 1 ms where the data support it: wherever the bound puts 1 ms beyond 3
      // standard deviations. That is every training session (~0.25 ms); the short free-form
      // test sessions' bound is 0.45-0.9 ms at the reference and 0.7-1.9 ms at t_touch = 0,
      // so no estimator meets 1 ms on every one of them (docs/sync.md).
      if (session == "train") {
        EXPECT_LE(s.crb_ref_ms, 1.0 / 3.0) << what;
      }
      if (s.crb_ref_ms <= 1.0 / 3.0) {
        EXPECT_LE(std::abs(s.ref_err_ms), 1.0) << what;
        ++supported;
      }
      sum_abs_ref += std::abs(s.ref_err_ms);
      ++n;
      // Trials: one per simulated episode (pause-separated), found from the contacts alone.
      io::H5Reader truth(dir / "truth" / (session + ".h5"), synth::kTruthFormat, synth::kTruthFormatVersion);
      const auto episodes = truth.ReadVector<double>("episodes/approach_start_s", -1, "s");
      EXPECT_EQ(r.trials.source, "contact_gaps");
      EXPECT_EQ(r.trials.names.size(), episodes.size()) << "seed " << c.seed << " " << session;
      if (session == "train") {
        EXPECT_EQ(episodes.size(), 41u);
        // A descriptor trial table (mocap clock) is honoured: two spans of whole
        // episodes; frames between and after them are not written.
        const auto leave = truth.ReadVector<double>("episodes/leave_end_s", -1, "s");
        const double a0 = episodes[0] - 0.05, a1 = leave[9] + 0.05, b0 = episodes[20] - 0.05, b1 = leave[30] + 0.05;
        const auto toml = dir / session / "session_trials.toml";
        std::ofstream(toml) << ReadText(dir / session / "session.toml")
                            << fmt::format("\n[[trials]]\nname = \"first\"\nbegin_s = {:.6f}\nend_s = {:.6f}\n"
                                           "\n[[trials]]\nname = \"second\"\nbegin_s = {:.6f}\nend_s = {:.6f}\n",
                                           a0, a1, b0, b1);
        const SyncResult rt = SynchronizeSession(ReadSessionDescriptor(toml), SyncOptions{});
        EXPECT_EQ(rt.trials.source, "descriptor");
        ASSERT_EQ(rt.trials.names.size(), 2u);
        EXPECT_EQ(rt.trials.names[1], "second");
        EXPECT_GT(rt.frames_outside_trials, 0);
        int rows0 = 0, rows1 = 0;
        for (std::size_t i = 0; i < rt.time_s.size(); ++i) {
          const double t = rt.time_s[i];
          ASSERT_TRUE((t >= a0 && t < a1) || (t >= b0 && t < b1)) << t;
          EXPECT_EQ(rt.trial[i], t < a1 ? 0 : 1);
          (rt.trial[i] == 0 ? rows0 : rows1) += 1;
        }
        EXPECT_EQ(rows0, rt.trials.rows[0]);
        EXPECT_EQ(rows1, rt.trials.rows[1]);
        EXPECT_GT(rows0, 100);
        EXPECT_GT(rows1, 100);
      }
    }
  }
  std::printf("clock |error| at the reference over %d sessions: mean %.3f ms; %d sessions where 1 ms is supported\n", n,
              sum_abs_ref / n, supported);
  EXPECT_GE(supported, 4);
}

}  // namespace HANDPOSE_TEST_FILE_ID
}  // namespace
}  // namespace handpose::sync
