// handpose-synth estimation -> handpose-sync, scored against the simulator's truth file
// (DIR/truth/<session>.h5, read only here): clock offset at t_touch = 0, drift, and the
// finger of every touch sample. Sessions at the README main job's scale (0.25), offsets
// of several seconds of both signs (forced with --offset), the simulator's random drift
// (10-80 ppm, either sign). Trials: the simulator's episode count, and a descriptor trial
// table honoured. Measured figures: docs/sync.md ("Accuracy").
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>

#include <fmt/format.h>

#include "handpose/io/h5_file.hpp"
#include "handpose/synth/estimation.hpp"
#include "handpose/sync/session_sync.hpp"
#include "testing/testing.hpp"

namespace handpose::sync {
namespace {

using handpose::testing::ReadText;
using handpose::testing::TempDir;

struct Score {
  double offset_err_ms = 0, se_ms = 0, drift_true = 0;
  double label_acc = 0;
  int samples = 0, unwritten = 0;
};

Score ScoreAgainstTruth(const SyncResult& r, const std::filesystem::path& truth_file) {
  io::H5Reader h5(truth_file, synth::kTruthFormat, synth::kTruthFormatVersion);
  Score s;
  s.offset_err_ms = (r.clock.offset_s - h5.ReadScalar("clock/offset_s", "s")) * 1e3;
  s.drift_true = h5.ReadScalar("clock/drift_ppm", "ppm");
  s.se_ms = r.trajectory.ok ? r.trajectory.offset_se_s * 1e3 : r.events.ok ? r.events.offset_se_s * 1e3 : 0.0;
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

TEST(SyncAgainstSynthTruth, MainJobScaleOverSeedsAndOffsets) {
  struct Case {
    std::uint64_t seed;
    double offset_s;
  };
  const Case cases[] = {{11, -7.25}, {12, 4.5}, {13, -0.6}};
  double sum_abs = 0, worst = 0;
  int n = 0, within_1ms = 0;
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
      std::printf("seed %d %s offset %+.3f s (drift %+.1f ppm): err %+.3f ms (se %.2f ms), drift %+.1f +- %.1f ppm, "
                  "%d+%d events, labels %.5f of %d (%d outside the mocap)\n",
                  static_cast<int>(c.seed), session.c_str(), c.offset_s, s.drift_true, s.offset_err_ms, s.se_ms,
                  r.clock.drift_ppm, r.clock.drift_se_ppm, r.events.matched_begins, r.events.matched_ends, s.label_acc,
                  s.samples, s.unwritten);
      EXPECT_TRUE(r.events.ok) << session;
      EXPECT_EQ(r.clock_source, "trajectory") << session << ": " << r.trajectory.reason;
      EXPECT_GE(s.label_acc, 0.99) << "seed " << c.seed << " " << session;
      EXPECT_GT(s.samples, 1000);
      // The final (trajectory) fit's cluster-robust standard error is honest: the error
      // stays within 3 of them. The 1 ms is NOT reached on every session at this
      // scale (docs/sync.md): the bounds are those measured on seeds 1-8 and seed 21's
      // forced offsets (train max 1.28 ms, test max 3.98 ms), not tuned to these seeds.
      EXPECT_LE(std::abs(s.offset_err_ms), 3.0 * s.se_ms + 0.3) << "seed " << c.seed << " " << session;
      EXPECT_LE(std::abs(s.offset_err_ms), session == "train" ? 1.5 : 4.0) << "seed " << c.seed << " " << session;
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
      sum_abs += std::abs(s.offset_err_ms);
      worst = std::max(worst, std::abs(s.offset_err_ms));
      within_1ms += std::abs(s.offset_err_ms) <= 1.0;
      ++n;
    }
  }
  std::printf("offset |error| over %d sessions: mean %.3f ms, max %.3f ms, %d within 1 ms\n", n, sum_abs / n, worst,
              within_1ms);
  EXPECT_LE(sum_abs / n, 1.5);
}

}  // namespace
}  // namespace handpose::sync
