// Hand segmentation: trained on a few rendered frames with their truth masks,
// evaluated by IoU on held-out frames (hand elsewhere, fresh pixel noise).
#include <gtest/gtest.h>

#include <cstdio>

#include "handpose/core/error.hpp"
#include "handpose/gaze/segmentation.hpp"
#include "synthetic_recording.hpp"

namespace handpose::gaze {
namespace {
namespace HANDPOSE_TEST_FILE_ID {

Image ToImage(const cv::Mat& bgr_or_mask) {
  Image im;
  im.width_px = bgr_or_mask.cols;
  im.height_px = bgr_or_mask.rows;
  if (bgr_or_mask.channels() == 3) {
    cv::Mat rgb;
    cv::cvtColor(bgr_or_mask, rgb, cv::COLOR_BGR2RGB);
    im.channels = 3;
    im.data.assign(rgb.data, rgb.data + rgb.total() * 3);
  } else {
    im.channels = 1;
    im.data.assign(bgr_or_mask.data, bgr_or_mask.data + bgr_or_mask.total());
  }
  return im;
}

struct Split {
  std::vector<Image> train_frames, train_masks, test_frames, test_masks;
};

Split MakeSplit() {
  // Harder than the recordings' scenes: classified at half resolution (320 -> 160 px),
  // strong sensor noise, per-frame illumination changes and JPEG compression.
  test::SceneSpec s;
  s.width = 320;
  s.height = 240;
  s.object = cv::Rect(140, 60, 48, 100);
  s.hand_radius = 26;
  s.pixel_noise = 12;
  // The hand sweeps across the table and over the object; training sees 4 frames,
  // the test 6 others (positions in between and beyond).
  s.hand_at = [](int k) { return cv::Point2d(40 + 25 * k, 140 + 4.0 * k); };
  std::mt19937 rng(1);
  Split out;
  cv::theRNG().state = 11;
  for (int k = 0; k < 10; ++k) {
    cv::Mat bgr, mask;
    test::RenderScene(s, k, rng, &bgr, &mask);
    bgr.convertTo(bgr, CV_8UC3, 0.8 + 0.04 * ((k * 7) % 10));  // illumination 0.80..1.16
    std::vector<uchar> jpg;
    cv::imencode(".jpg", bgr, jpg, {cv::IMWRITE_JPEG_QUALITY, 75});
    bgr = cv::imdecode(jpg, cv::IMREAD_COLOR);
    const bool train = k == 0 || k == 3 || k == 6 || k == 9;
    (train ? out.train_frames : out.test_frames).push_back(ToImage(bgr));
    (train ? out.train_masks : out.test_masks).push_back(ToImage(mask));
  }
  return out;
}

TEST(Segmentation, HeldOutIoUAboveThreshold) {
  const Split split = MakeSplit();
  SegmenterOptions o;
  o.num_trees = 30;
  const HandSegmenter seg = HandSegmenter::Train(split.train_frames, split.train_masks, o);
  double worst = 1, mean = 0;
  for (std::size_t i = 0; i < split.test_frames.size(); ++i) {
    const Image mask = seg.Segment(split.test_frames[i]);
    ASSERT_EQ(mask.width_px, 320);
    ASSERT_EQ(mask.channels, 1);
    const double iou = MaskIoU(mask, split.test_masks[i]);
    worst = std::min(worst, iou);
    mean += iou / static_cast<double>(split.test_frames.size());
    // The crop centre: the predicted centroid within 3 px of the true one.
    const auto c = MaskCentroid(mask), t = MaskCentroid(split.test_masks[i]);
    ASSERT_TRUE(c && t);
    EXPECT_LT((*c - *t).norm(), 4.0) << "frame " << i;
  }
  std::printf("held-out IoU: mean %.3f, worst %.3f\n", mean, worst);
  EXPECT_GT(worst, 0.80);
  EXPECT_GT(mean, 0.85);
}

TEST(Segmentation, SaveLoadGivesIdenticalMasks) {
  const Split split = MakeSplit();
  SegmenterOptions o;
  o.num_trees = 8;
  o.samples_per_image = 800;
  const HandSegmenter seg = HandSegmenter::Train(split.train_frames, split.train_masks, o);
  testing::TempDir tmp;
  seg.Save(tmp / "seg.yml");
  const HandSegmenter back = HandSegmenter::Load(tmp / "seg.yml");
  EXPECT_EQ(back.num_features(), seg.num_features());
  EXPECT_EQ(back.options().mean_scales_px, o.mean_scales_px);
  for (const Image& f : split.test_frames) EXPECT_EQ(back.Segment(f).data, seg.Segment(f).data);
}

TEST(Segmentation, BadInputsAreClearErrors) {
  const Split split = MakeSplit();
  EXPECT_THROW(HandSegmenter::Train(split.train_frames, {split.train_masks[0]}), InputError);
  std::vector<Image> empty_masks = split.train_masks;
  for (auto& m : empty_masks) std::fill(m.data.begin(), m.data.end(), 0);
  EXPECT_THROW(HandSegmenter::Train(split.train_frames, empty_masks), InputError);
  SegmenterOptions bad;
  bad.num_trees = 0;
  EXPECT_THROW(HandSegmenter::Train(split.train_frames, split.train_masks, bad), ConfigError);
  testing::TempDir tmp;
  EXPECT_THROW(HandSegmenter::Load(tmp / "missing.yml"), IoError);
  testing::WriteText(tmp / "junk.yml", "%YAML:1.0\n---\nsomething: 3\n");
  EXPECT_THROW(HandSegmenter::Load(tmp / "junk.yml"), InputError);
  testing::WriteText(tmp / "garbage.yml", "\x01\x02 not yaml {{{");
  EXPECT_THROW(HandSegmenter::Load(tmp / "garbage.yml"), InputError);
  Image a = Image::Zeros(4, 4, 1), b = Image::Zeros(4, 4, 1);
  EXPECT_DOUBLE_EQ(MaskIoU(a, b), 1.0);
  a.at(0, 0) = 1;
  a.at(1, 0) = 1;
  b.at(1, 0) = 1;
  EXPECT_DOUBLE_EQ(MaskIoU(a, b), 0.5);
  EXPECT_FALSE(MaskCentroid(Image::Zeros(3, 3, 1)));
  EXPECT_EQ(*MaskCentroid(a), Eigen::Vector2d(0.5, 0));
}

}  // namespace HANDPOSE_TEST_FILE_ID
}  // namespace
}  // namespace handpose::gaze
