// SubsampleFrames (--frame-stride): kept rows are every K-th frame of each trial with all their
// per-row data; touching points on dropped frames move to the nearest kept frame of their grasp.
// Checked row by row against the original samples, looked up by (trial, frame_index).
#include <map>

#include <gtest/gtest.h>

#include "handpose/core/error.hpp"
#include "handpose/eval/subsample.hpp"
#include "synthetic_grasps.hpp"

namespace handpose::eval {
namespace {
namespace HANDPOSE_TEST_FILE_ID {

TEST(SubsampleFrames, KeepsEveryKthFrameAndSnapsTouches) {
  // touch_offset 7 with stride 3: grasp begins are at multiples of 20 (+8), so touches fall on
  // dropped frames in some grasps and on kept ones in others.
  io::GraspSamples s = testing::SyntheticGrasps({.subjects = 2, .objects = 2, .classes = 3, .touch_offset = 7});
  s.image_height = s.image_width = 2;
  s.crop_height = s.crop_width = 1;
  for (std::int64_t r = 0; r < s.size(); ++r) {
    for (int k = 0; k < 12; ++k) s.image.push_back(static_cast<std::uint8_t>((r * 7 + k) % 251));
    for (int k = 0; k < 3; ++k) s.hand_crop.push_back(static_cast<std::uint8_t>((r * 3 + k) % 253));
  }
  std::map<std::pair<int, int>, std::int64_t> row_of;
  for (std::int64_t r = 0; r < s.size(); ++r) row_of[{s.trial[r], s.frame_index[r]}] = r;

  const int stride = 3;
  const io::GraspSamples o = SubsampleFrames(s, stride);
  std::int64_t expected_rows = 0;
  for (const auto& span : io::TrialSpans(s)) expected_rows += (span.end - span.begin + stride - 1) / stride;
  ASSERT_EQ(o.size(), expected_rows);
  int snapped = 0, unchanged = 0;
  for (std::int64_t k = 0; k < o.size(); ++k) {
    EXPECT_EQ(o.frame_index[k] % stride, 0);  // synthetic trials start at frame 0
    const std::int64_t r = row_of.at({o.trial[k], o.frame_index[k]});
    EXPECT_EQ(o.label[k], s.label[r]);
    EXPECT_EQ(o.subject[k], s.subject[r]);
    EXPECT_EQ(o.time_s[k], s.time_s[r]);
    EXPECT_EQ(o.gaze_rel(k, 0), s.gaze_rel(r, 0));
    EXPECT_EQ(o.gaze_rel(k, 1), s.gaze_rel(r, 1));
    for (int c = 0; c < 12; ++c) EXPECT_EQ(o.image[k * 12 + c], s.image[r * 12 + c]);
    for (int c = 0; c < 3; ++c) EXPECT_EQ(o.hand_crop[k * 3 + c], s.hand_crop[r * 3 + c]);
    if (s.touch_frame[r] < 0) {
      EXPECT_EQ(o.touch_frame[k], -1);
      continue;
    }
    // Brute force: the kept frame of this grasp nearest the true touch (earlier on ties).
    const int t = s.touch_frame[r];
    int best = -1;
    for (std::int64_t j = 0; j < s.size(); ++j)
      if (s.trial[j] == s.trial[r] && s.touch_frame[j] == t && s.frame_index[j] % stride == 0 &&
          (best < 0 || std::abs(s.frame_index[j] - t) < std::abs(best - t)))
        best = s.frame_index[j];
    EXPECT_EQ(o.touch_frame[k], best);
    EXPECT_LE(std::abs(o.touch_frame[k] - t), stride / 2);
    (o.touch_frame[k] == t ? unchanged : snapped)++;
  }
  EXPECT_GT(snapped, 0);
  EXPECT_GT(unchanged, 0);
}

TEST(SubsampleFrames, StrideOneIsIdentityAndZeroIsRefused) {
  const io::GraspSamples s = testing::SyntheticGrasps();
  const io::GraspSamples o = SubsampleFrames(s, 1);
  EXPECT_EQ(o.frame_index, s.frame_index);
  EXPECT_EQ(o.touch_frame, s.touch_frame);
  EXPECT_THROW(SubsampleFrames(s, 0), UsageError);
}

}  // namespace HANDPOSE_TEST_FILE_ID
}  // namespace
}  // namespace handpose::eval
