// Gaze preprocessing: resampling checked against a brute-force second
// implementation and against numpy on the real Pupil timestamps; windows and
// box-relative coordinates on hand-built cases with closed-form answers.
#include "handpose/gaze/gaze_preprocess.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <sstream>

#include "handpose/core/error.hpp"
#include "handpose/core/rng.hpp"
#include "testing/testing.hpp"

namespace handpose::gaze {
namespace {
namespace HANDPOSE_TEST_FILE_ID {

using namespace handpose::io;  // the readers and recording types the preprocessing takes

namespace fs = std::filesystem;

// 60 Hz trace with position (t, 2t)/10 and confidence alternating 0.9 / 0.3,
// plus a 0.5 s hole starting at 1.0 s.
io::GazeRecording Trace() {
  io::GazeRecording r;
  r.source = "trace";
  for (int i = 0; i < 180; ++i) {
    const double t = i / 60.0;
    if (t >= 1.0 && t < 1.5) continue;
    io::GazeSample s;
    s.time_s = t;
    s.position_norm = Eigen::Vector2d(t / 10, 2 * t / 10);
    s.confidence = i % 2 == 0 ? 0.9 : 0.3;
    s.valid = true;
    r.samples.push_back(s);
  }
  return r;
}

// Brute force: every sample against every frame, nearest frame by distance.
std::vector<FrameGaze> BruteForceMean(const io::GazeRecording& r, const std::vector<double>& frames, double min_conf) {
  std::vector<FrameGaze> out(frames.size());
  std::vector<Eigen::Vector2d> sum(frames.size(), Eigen::Vector2d::Zero());
  const double first_lo = frames[0] - 0.5 * (frames[1] - frames[0]);
  const std::size_t n = frames.size();
  const double last_hi = frames[n - 1] + 0.5 * (frames[n - 1] - frames[n - 2]);
  for (const auto& s : r.samples) {
    if (!s.valid || s.confidence < min_conf || s.time_s < first_lo || s.time_s >= last_hi) continue;
    std::size_t best = 0;
    for (std::size_t k = 1; k < n; ++k) {
      // Ties (exact midpoints) go to the later frame, as [lo, hi) intervals do.
      if (std::abs(s.time_s - frames[k]) <= std::abs(s.time_s - frames[best])) best = k;
    }
    sum[best] += s.position_norm;
    ++out[best].num_samples;
  }
  for (std::size_t k = 0; k < n; ++k) {
    out[k].time_s = frames[k];
    if (out[k].num_samples > 0) {
      out[k].missing = false;
      out[k].position_norm = sum[k] / static_cast<double>(out[k].num_samples);
    }
  }
  return out;
}

TEST(GazeResample, IntervalMeanMatchesBruteForceAndClosedForm) {
  const io::GazeRecording r = Trace();
  const auto frames = UniformFrameTimes(0.0, 24.0, 72);  // 3 s of 24 fps video
  const auto got = ResampleToFrames(r, frames);
  const auto ref = BruteForceMean(r, frames, kPupilMinConfidence);
  ASSERT_EQ(got.size(), 72u);
  std::size_t missing = 0;
  for (std::size_t k = 0; k < got.size(); ++k) {
    EXPECT_EQ(got[k].missing, ref[k].missing) << "frame " << k;
    EXPECT_EQ(got[k].num_samples, ref[k].num_samples) << "frame " << k;
    missing += got[k].missing;
    if (got[k].missing) continue;
    EXPECT_NEAR(got[k].position_norm.x(), ref[k].position_norm.x(), 1e-12);
    // Position is linear in time, so the mean position is position(mean time),
    // and y = 2 x exactly.
    EXPECT_NEAR(got[k].position_norm.y(), 2 * got[k].position_norm.x(), 1e-12);
  }
  // Frame k covers [k - 0.5, k + 0.5)/24 s. Usable samples (confidence 0.9)
  // are every 1/30 s, so each frame outside the 1.0..1.5 s hole has one;
  // frames 25..35 lie inside it, and frame 24 ([0.979, 1.021) s) only holds
  // a 0.3-confidence sample: 12 missing frames.
  for (std::size_t k = 24; k <= 35; ++k) EXPECT_TRUE(got[k].missing) << k;
  EXPECT_FALSE(got[23].missing);
  EXPECT_FALSE(got[36].missing);
  EXPECT_EQ(missing, 12u);
  // Frame 0 covers [-1/48, 1/48): samples at 0 (conf 0.9) and 1/60 (conf 0.3) -> only t = 0.
  EXPECT_EQ(got[0].num_samples, 1u);
  EXPECT_DOUBLE_EQ(got[0].position_norm.x(), 0.0);
}

TEST(GazeResample, NearestValidAgreesOnMissingFrames) {
  const io::GazeRecording r = Trace();
  const auto frames = UniformFrameTimes(0.0, 24.0, 72);
  FrameResampleOptions o;
  o.method = FrameResampling::kNearestValid;
  const auto nearest = ResampleToFrames(r, frames, o);
  const auto mean = ResampleToFrames(r, frames);
  for (std::size_t k = 0; k < frames.size(); ++k) {
    EXPECT_EQ(nearest[k].missing, mean[k].missing) << k;
    if (nearest[k].missing) continue;
    // The chosen sample is a usable one, and no usable sample is nearer.
    const double t_sel = nearest[k].position_norm.x() * 10;
    for (const auto& s : r.samples) {
      if (s.confidence < kPupilMinConfidence) continue;
      EXPECT_GE(std::abs(s.time_s - frames[k]) + 1e-12, std::abs(t_sel - frames[k]));
    }
  }
  // A wide gap fills the hole from its edges.
  o.max_gap_s = 0.3;
  const auto wide = ResampleToFrames(r, frames, o);
  // 1.25 s: usable samples at 0.9667 s (0.283 s away) and 1.5 s (0.25 s away).
  EXPECT_FALSE(wide[30].missing);
  EXPECT_DOUBLE_EQ(wide[30].position_norm.x(), 1.5 / 10);
}

TEST(GazeResample, RejectsBadFrameTimes) {
  const io::GazeRecording r = Trace();
  EXPECT_THROW(ResampleToFrames(r, {0.5}), InputError);
  EXPECT_THROW(ResampleToFrames(r, {0.0, 0.1, 0.1}), InputError);
  EXPECT_THROW(UniformFrameTimes(0.0, 0.0, 3), InputError);
}

TEST(GazeResample, RealPupilTimestampsAgainstNumpy) {
  HANDPOSE_REQUIRE_FIXTURES();
  HANDPOSE_REQUIRE_PYTHON_MODULE("numpy");
  const fs::path dir = testing::FixturesDir() / "gaze" / "pupil-core" / "vedb-test-recording";
  const auto gaze_t = ReadPupilTimestamps(dir / "gaze_timestamps.npy");
  const auto world_t = ReadPupilTimestamps(dir / "world_timestamps.npy");
  // A recording from the (unsorted) gaze timestamps; position = time, so the
  // per-frame mean is the mean timestamp.
  io::GazeRecording r;
  r.source = dir / "gaze_timestamps.npy";
  for (const double t : gaze_t) {
    io::GazeSample s;
    s.time_s = t;
    s.position_norm = Eigen::Vector2d(t, 0);
    s.confidence = 1;
    s.valid = true;
    r.samples.push_back(s);
  }
  std::stable_sort(r.samples.begin(), r.samples.end(),
                   [](const io::GazeSample& a, const io::GazeSample& b) { return a.time_s < b.time_s; });
  const auto frames = ResampleToFrames(r, world_t);
  const auto out = testing::RunProcess(
      {testing::DebianPython(), "-c",
       "import numpy as np\n"
       "g = np.load('" + (dir / "gaze_timestamps.npy").string() + "'); w = np.load('" +
           (dir / "world_timestamps.npy").string() +
           "')\n"
           "edges = np.concatenate([[w[0] - (w[1] - w[0]) / 2], (w[1:] + w[:-1]) / 2, [w[-1] + (w[-1] - w[-2]) / 2]])\n"
           "k = np.searchsorted(edges, g, side='right') - 1\n"
           "ok = (k >= 0) & (k < len(w))\n"
           "cnt = np.bincount(k[ok], minlength=len(w)); s = np.bincount(k[ok], weights=g[ok], minlength=len(w))\n"
           "print((cnt == 0).sum(), ' '.join(str(c) for c in cnt))\n"
           "print(' '.join(repr(x) for x in np.where(cnt > 0, s / np.maximum(cnt, 1), 0)))\n"});
  ASSERT_EQ(out.exit_code, 0) << out.err;
  std::istringstream in(out.out);
  std::size_t n_missing = 0;
  in >> n_missing;
  std::size_t got_missing = 0;
  for (const auto& f : frames) got_missing += f.missing;
  EXPECT_EQ(got_missing, n_missing);
  for (std::size_t k = 0; k < frames.size(); ++k) {
    std::size_t c = 0;
    in >> c;
    ASSERT_EQ(frames[k].num_samples, c) << "world frame " << k;
  }
  for (std::size_t k = 0; k < frames.size(); ++k) {
    double m = 0;
    in >> m;
    if (frames[k].missing) continue;
    ASSERT_NEAR(frames[k].position_norm.x(), m, 1e-9) << "world frame " << k;
  }
}

TEST(GazeWindows, IndexRangesOfTheLastLFrames) {
  const auto w = SlidingWindows(5, {3, true});
  ASSERT_EQ(w.size(), 5u);
  const std::vector<std::pair<std::size_t, std::size_t>> expected = {{0, 1}, {0, 2}, {0, 3}, {1, 4}, {2, 5}};
  for (std::size_t t = 0; t < 5; ++t) {
    EXPECT_EQ(w[t].target, t);
    EXPECT_EQ(w[t].begin, expected[t].first);
    EXPECT_EQ(w[t].end, expected[t].second);
  }
  const auto full = SlidingWindows(60, {kTaskGazeWindowLength, false});
  ASSERT_EQ(full.size(), 60u - 12u);
  EXPECT_EQ(full.front().target, 12u);
  for (const auto& x : full) {
    EXPECT_EQ(x.size(), 13u);
    EXPECT_EQ(x.end, x.target + 1);
  }
  EXPECT_EQ(SlidingWindows(10).back().size(), 10u);  // default L = 50, partial
  EXPECT_EQ(SlidingWindows(49, {50, false}).size(), 0u);
  EXPECT_THROW(SlidingWindows(10, {0, true}), InputError);
  std::vector<FrameGaze> g(5);
  g[1].missing = false;
  g[3].missing = false;
  EXPECT_EQ(CountMissing(w[4], g), 2u);  // frames 2, 4 of [2, 5)
}

TEST(GazeBoxes, RelativeToUpperLeftCorner) {
  const io::FrameSize frame{1280, 960};
  io::ObjectBox box;
  box.frame = 7;
  box.x_px = 600;
  box.y_px = 400;
  box.w_px = 80;
  box.h_px = 160;
  const Eigen::Vector2d rel = GazeRelativeToBox({0.5, 0.5}, box, frame);
  EXPECT_DOUBLE_EQ(rel.x(), 40);
  EXPECT_DOUBLE_EQ(rel.y(), 80);
  const Eigen::Vector2d unit = GazeRelativeToBox({0.5, 0.5}, box, frame, true);
  EXPECT_DOUBLE_EQ(unit.x(), 0.5);
  EXPECT_DOUBLE_EQ(unit.y(), 0.5);

  // Random gaze and boxes: the relative position plus the corner gives the gaze back.
  Rng rng(7);
  io::ObjectBoxTrack track;
  for (int f = 0; f < 10; ++f) {
    if (f == 4 || f == 5 || f == 6) continue;  // detector lost the box
    io::ObjectBox b;
    b.frame = 100 + f;
    b.x_px = rng.Uniform(0, 1000);
    b.y_px = rng.Uniform(0, 700);
    b.w_px = rng.Uniform(20, 200);
    b.h_px = rng.Uniform(20, 200);
    track.boxes.push_back(b);
  }
  std::vector<FrameGaze> per_frame(10);
  for (auto& g : per_frame) {
    g.missing = false;
    g.position_norm = Eigen::Vector2d(rng.Uniform(0, 1), rng.Uniform(0, 1));
  }
  per_frame[2].missing = true;
  BoxRelativeOptions o;
  o.max_hold_frames = 2;
  const auto rel_all = GazeRelativeToBoxes(per_frame, 100, track, frame, o);
  ASSERT_EQ(rel_all.size(), 10u);
  EXPECT_TRUE(rel_all[2].missing);                        // gaze missing
  EXPECT_TRUE(rel_all[4].box_held && rel_all[5].box_held);  // frames 104, 105 reuse 103's box
  EXPECT_TRUE(rel_all[6].missing);                        // beyond the hold
  for (std::size_t k = 0; k < 10; ++k) {
    if (rel_all[k].missing) continue;
    const io::ObjectBox* b = track.Find(100 + static_cast<std::int64_t>(k));
    if (!b) b = track.Find(103);
    const Eigen::Vector2d px = NormToPixels(per_frame[k].position_norm, frame);
    EXPECT_NEAR(rel_all[k].position.x() + b->x_px, px.x(), 1e-9);
    EXPECT_NEAR(rel_all[k].position.y() + b->y_px, px.y(), 1e-9);
  }
}

TEST(GazeConfidence, DropLowConfidenceCountsInTheLog) {
  io::GazeRecording r = Trace();
  const std::size_t n = r.samples.size();
  const auto kept = DropLowConfidence(r, 0.6);
  EXPECT_EQ(kept.samples.size(), (n + 1) / 2);
  ASSERT_FALSE(kept.repair_log.empty());
  EXPECT_NE(kept.repair_log.back().find("dropped"), std::string::npos);
  for (const auto& s : kept.samples) EXPECT_GE(s.confidence, 0.6);
  EXPECT_EQ(DropLowConfidence(r, 0.95).samples.size(), 0u);
}

}  // namespace HANDPOSE_TEST_FILE_ID
}  // namespace
}  // namespace handpose::gaze
