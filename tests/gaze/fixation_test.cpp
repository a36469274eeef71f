// I-VT and I-DT against a hand-built trace whose fixation samples are known by
// construction (the expected ranges are worked out in the comments below).
#include <gtest/gtest.h>

#include "handpose/core/error.hpp"
#include "handpose/gaze/fixation.hpp"

namespace handpose::gaze {
namespace {
namespace HANDPOSE_TEST_FILE_ID {

// 100 Hz. Samples:
//   0..29   fixation A at (0, 0)            (tiny +-0.02 deg jitter)
//   30..33  saccade (2,1) (4,2) (6,3) (8,4)  -> 223.6 deg/s
//   34..69  fixation B at (10, 5)
//   70..72  invalid (blink)
//   73..99  fixation C at (10, 5.2)
//   100..105 a 0.05 s stop at (20, 0) (too short), entered by a saccade
//   106..109 saccade back (18,1) (16,2) (14,3) (12,4)
//   110..139 fixation D at (10, 5), then a time gap of 0.2 s
//   140..169 fixation E at (10, 5) after the gap
GazeTrace HandBuiltTrace() {
  GazeTrace t;
  auto add = [&](double x, double y, bool valid = true) {
    const std::size_t i = t.time_s.size();
    double time = static_cast<double>(i) * 0.01;
    if (i >= 140) time += 0.2;
    const double jitter = (i % 2 == 0 ? 0.02 : -0.02);
    t.time_s.push_back(time);
    t.position_deg.emplace_back(x + jitter, y - jitter);
    t.position_norm.emplace_back(0, 0);
    t.valid.push_back(valid ? 1 : 0);
  };
  for (int i = 0; i < 30; ++i) add(0, 0);
  for (int i = 1; i <= 4; ++i) add(2 * i, i);
  for (int i = 34; i < 70; ++i) add(10, 5);
  for (int i = 70; i < 73; ++i) add(0, 0, false);
  for (int i = 73; i < 100; ++i) add(10, 5.2);
  // Saccade (10,5.2) -> (20,0) lands directly: sample 100 is the first at (20,0).
  for (int i = 100; i < 106; ++i) add(20, 0);
  for (int i = 1; i <= 4; ++i) add(20 - 2 * i, i);
  for (int i = 110; i < 140; ++i) add(10, 5);
  for (int i = 140; i < 170; ++i) add(10, 5);
  return t;
}

struct Range {
  std::size_t begin, end;
  bool operator==(const Range&) const = default;
};
std::vector<Range> Ranges(const std::vector<Fixation>& f) {
  std::vector<Range> r;
  for (const auto& x : f) r.push_back({x.begin, x.end});
  return r;
}

TEST(Fixation, IvtMatchesHandBuiltTraceSampleForSample) {
  IvtOptions o;
  o.velocity_threshold_deg_s = 30;
  o.min_duration_s = 0.1;
  o.max_gap_s = 0.05;
  const auto f = DetectFixationsIvt(HandBuiltTrace(), o);
  // Backward differences: the first sample after a saccade is still fast, so B starts
  // at 35 and D at 111 (110's velocity comes from 109 at (12,4)). The blink breaks the
  // links 69->70 and 72->73; 73 borrows 74's velocity (slow). 100..105 is slow from 101
  // but lasts 0.04 s < 0.1 s. The 0.2 s gap splits D from E; 140 borrows 141's velocity.
  const std::vector<Range> expected{{0, 30}, {35, 70}, {73, 100}, {111, 140}, {140, 170}};
  EXPECT_EQ(Ranges(f), expected);
  ASSERT_EQ(f.size(), 5u);
  EXPECT_DOUBLE_EQ(f[0].start_s, 0.0);
  EXPECT_DOUBLE_EQ(f[0].end_s, 0.29);
  // Samples 35..69: 18 odd (-0.02 in x) and 17 even (+0.02): mean jitter -0.02/35.
  EXPECT_NEAR(f[1].centroid_deg.x(), 10.0 - 0.02 / 35, 1e-12);
  EXPECT_NEAR(f[1].centroid_deg.y(), 5.0 + 0.02 / 35, 1e-12);
  EXPECT_NEAR(f[4].start_s, 1.60, 1e-12);
}

TEST(Fixation, IdtMatchesHandBuiltTraceSampleForSample) {
  IdtOptions o;
  o.dispersion_threshold_deg = 1.0;
  o.min_duration_s = 0.1;
  o.max_gap_s = 0.05;
  const auto f = DetectFixationsIdt(HandBuiltTrace(), o);
  // Dispersion windows include the first landed sample: B from 34, D from 110.
  // 73..99 at y=5.2 cannot join B (the blink breaks the chain). 100..105 spans 0.05 s,
  // shorter than the 0.1 s window, and windows starting there reach the saccade.
  const std::vector<Range> expected{{0, 30}, {34, 70}, {73, 100}, {110, 140}, {140, 170}};
  EXPECT_EQ(Ranges(f), expected);
}

TEST(Fixation, IdtThresholdSplitsOrMergesAsDispersionDictates) {
  // Two clusters 0.6 deg apart in x, both without jitter, linked.
  GazeTrace t;
  for (int i = 0; i < 40; ++i) {
    t.time_s.push_back(i * 0.01);
    t.position_deg.emplace_back(i < 20 ? 0.0 : 0.6, 0.0);
    t.valid.push_back(1);
  }
  IdtOptions o;
  o.min_duration_s = 0.1;
  o.dispersion_threshold_deg = 0.7;  // both clusters fit: one fixation
  EXPECT_EQ(Ranges(DetectFixationsIdt(t, o)), (std::vector<Range>{{0, 40}}));
  o.dispersion_threshold_deg = 0.5;  // they do not: two fixations
  EXPECT_EQ(Ranges(DetectFixationsIdt(t, o)), (std::vector<Range>{{0, 20}, {20, 40}}));
  // I-VT sees one fast step (0.6 deg in 10 ms = 60 deg/s) at sample 20.
  IvtOptions v;
  v.min_duration_s = 0.1;
  EXPECT_EQ(Ranges(DetectFixationsIvt(t, v)), (std::vector<Range>{{0, 20}, {21, 40}}));
}

TEST(Fixation, LabelsAndDegreesConversion) {
  Fixation a, b;
  a.begin = 1;
  a.end = 3;
  b.begin = 4;
  b.end = 6;
  const auto labels = FixationLabels(6, {a, b});
  EXPECT_EQ(labels, (std::vector<int>{-1, 0, 0, -1, 1, 1}));
  // Pinhole: the right edge of the image is hfov/2 away from the axis.
  const io::FrameSize frame{320, 240};
  EXPECT_NEAR(NormToDegrees({1.0, 0.5}, frame, 60).x(), 30.0, 1e-12);
  EXPECT_NEAR(NormToDegrees({0.5, 0.5}, frame, 60).norm(), 0.0, 1e-12);
  // Top edge: atan(120 / f), f = 160 / tan(30 deg).
  EXPECT_NEAR(NormToDegrees({0.5, 0.0}, frame, 60).y(), -std::atan(120 / (160 / std::tan(M_PI / 6))) * 180 / M_PI, 1e-12);
}

TEST(Fixation, RejectsBadTracesAndMethods) {
  GazeTrace t;
  t.time_s = {0.0, 0.01, 0.005};
  t.position_deg.assign(3, Eigen::Vector2d::Zero());
  t.valid.assign(3, 1);
  EXPECT_THROW(DetectFixationsIvt(t), InputError);
  EXPECT_THROW(DetectFixationsIdt(t), InputError);
  t.valid.pop_back();
  EXPECT_THROW(DetectFixationsIdt(t), Error);
  EXPECT_THROW(ParseFixationMethod("ivx"), ConfigError);
  EXPECT_EQ(ParseFixationMethod("ivt"), FixationMethod::kIvt);
}

}  // namespace HANDPOSE_TEST_FILE_ID
}  // namespace
}  // namespace handpose::gaze
