// The Darknet loading path with a tiny model built here: [net] 32x32, an 8x8
// max-pool (4x4 grid), one 1x1 convolution and a [yolo] layer with 3 anchors and
// 1 class. Weights: zero except biases and one objectness weight on the red
// channel, so every output row has a closed form (YOLOv3 decoding).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <fstream>

#include "handpose/core/error.hpp"
#include "handpose/gaze/detector.hpp"
#include "testing/testing.hpp"

namespace handpose::gaze {
namespace {
namespace HANDPOSE_TEST_FILE_ID {

constexpr int kGrid = 4, kAnchors = 3, kPerAnchor = 6;  // x y w h obj class
const double kAnchorPx[kAnchors] = {8, 16, 24};
const char* kCfg = R"([net]
width=32
height=32
channels=3

[maxpool]
size=8
stride=8

[convolutional]
filters=18
size=1
stride=1
pad=0
activation=linear

[yolo]
mask=0,1,2
anchors=8,8, 16,16, 24,24
classes=1
num=3
)";

double Sigmoid(double x) { return 1 / (1 + std::exp(-x)); }

// Biases per filter a*6 + k: tx = ty = 0, tw = ln 2 (twice the anchor width), th = 0,
// objectness -4 (+8 * red for anchor 0), class +4.
void WriteWeights(const std::filesystem::path& path, std::size_t drop_floats = 0) {
  std::vector<float> bias(18, 0.f), w(18 * 3, 0.f);
  for (int a = 0; a < kAnchors; ++a) {
    bias[a * 6 + 2] = static_cast<float>(std::log(2.0));
    bias[a * 6 + 4] = -4.f;
    bias[a * 6 + 5] = 4.f;
  }
  w[4 * 3 + 0] = 8.f;  // filter 4 (anchor 0 objectness), input channel 0 (R)
  std::ofstream out(path, std::ios::binary);
  const std::int32_t header[3] = {0, 2, 0};
  const std::uint64_t seen = 0;
  out.write(reinterpret_cast<const char*>(header), sizeof header);
  out.write(reinterpret_cast<const char*>(&seen), sizeof seen);
  std::vector<float> all = bias;
  all.insert(all.end(), w.begin(), w.end());
  all.resize(all.size() - drop_floats);
  out.write(reinterpret_cast<const char*>(all.data()), static_cast<std::streamsize>(all.size() * sizeof(float)));
}

// Darknet's 8x8 max-pool pads (size - 1) / 2: grid cell i pools net pixels [8i-3, 8i+4]
// (or [8i-4, 8i+3]); red at net [8i-1, 8i+2] lies in cell i only.
Image RedSquareImage(int cell_x, int cell_y) {
  Image im = Image::Zeros(64, 64, 3);  // twice the net size: boxes scale to the frame
  for (int y = cell_y * 16 - 2; y < cell_y * 16 + 6; ++y)
    for (int x = cell_x * 16 - 2; x < cell_x * 16 + 6; ++x) im.at(x, y, 0) = 255;
  return im;
}

TEST(Darknet, TinyModelLoadsAndMatchesClosedForm) {
  testing::TempDir tmp;
  testing::WriteText(tmp / "tiny.cfg", kCfg);
  WriteWeights(tmp / "tiny.weights");
  const DarknetDetector det(tmp / "tiny.cfg", tmp / "tiny.weights");
  EXPECT_EQ(det.input_width_px(), 32);
  EXPECT_EQ(det.input_height_px(), 32);
  ASSERT_EQ(det.output_layers().size(), 1u);
  const Image img = RedSquareImage(1, 2);
  const Eigen::MatrixXf raw = det.RawOutput(img);
  ASSERT_EQ(raw.rows(), kGrid * kGrid * kAnchors);
  ASSERT_EQ(raw.cols(), kPerAnchor);
  // Every (cell, anchor) appears once; match rows by their decoded centre and size.
  int matched = 0;
  for (int cy = 0; cy < kGrid; ++cy)
    for (int cx = 0; cx < kGrid; ++cx)
      for (int a = 0; a < kAnchors; ++a) {
        const double x = (cx + 0.5) / kGrid, y = (cy + 0.5) / kGrid;
        const double w = 2 * kAnchorPx[a] / 32, h = kAnchorPx[a] / 32;
        const double red = (a == 0 && cx == 1 && cy == 2) ? 1.0 : 0.0;
        const double obj = Sigmoid(-4 + 8 * red);
        // OpenCV's yolo layer writes objectness x class probability, and 0 where
        // that product is below its threshold (0.2, Darknet's default).
        const double cls = obj * Sigmoid(4) > 0.2 ? obj * Sigmoid(4) : 0.0;
        for (Eigen::Index r = 0; r < raw.rows(); ++r) {
          if (std::abs(raw(r, 0) - x) < 1e-5 && std::abs(raw(r, 1) - y) < 1e-5 && std::abs(raw(r, 2) - w) < 1e-5 &&
              std::abs(raw(r, 3) - h) < 1e-5) {
            EXPECT_NEAR(raw(r, 4), obj, 1e-5) << cx << "," << cy << " anchor " << a;
            EXPECT_NEAR(raw(r, 5), cls, 1e-5) << cx << "," << cy << " anchor " << a;
            ++matched;
            break;
          }
        }
      }
  EXPECT_EQ(matched, kGrid * kGrid * kAnchors);
  // Only the red cell passes the threshold: one box centred on it, in frame pixels.
  const auto dets = det.Detect(img);
  ASSERT_EQ(dets.size(), 1u);
  EXPECT_NEAR(dets[0].x_px + dets[0].w_px / 2, 1.5 * 16, 1e-3);
  EXPECT_NEAR(dets[0].y_px + dets[0].h_px / 2, 2.5 * 16, 1e-3);
  EXPECT_NEAR(dets[0].w_px, 0.5 * 64, 1e-3);
  EXPECT_NEAR(dets[0].h_px, 0.25 * 64, 1e-3);
  EXPECT_NEAR(dets[0].confidence, Sigmoid(4) * Sigmoid(4), 1e-5);
  BoxTrackBuilder b;
  b.object = "bottle";
  b.Add(7, dets, 64, 64);
  b.Add(8, {}, 64, 64);
  ASSERT_EQ(b.track.boxes.size(), 1u);
  EXPECT_EQ(b.track.Find(7, "bottle")->x_px, dets[0].x_px);
}

TEST(Darknet, BadFilesAreClearErrors) {
  testing::TempDir tmp;
  testing::WriteText(tmp / "tiny.cfg", kCfg);
  WriteWeights(tmp / "tiny.weights");
  EXPECT_THROW(DarknetDetector(tmp / "missing.cfg", tmp / "tiny.weights"), IoError);
  EXPECT_THROW(DarknetDetector(tmp / "tiny.cfg", tmp / "missing.weights"), IoError);
  testing::WriteText(tmp / "nonet.cfg", "[convolutional]\nfilters=3\n");
  EXPECT_THROW(DarknetDetector(tmp / "nonet.cfg", tmp / "tiny.weights"), InputError);
  testing::WriteText(tmp / "nosize.cfg", "[net]\nchannels=3\n");
  EXPECT_THROW(DarknetDetector(tmp / "nosize.cfg", tmp / "tiny.weights"), InputError);
  testing::WriteText(tmp / "short.weights", "abc");
  EXPECT_THROW(DarknetDetector(tmp / "tiny.cfg", tmp / "short.weights"), InputError);
  testing::WriteText(tmp / "layer.cfg", std::string(kCfg) + "\n[nosuchlayer]\nx=1\n");
  EXPECT_THROW(DarknetDetector(tmp / "layer.cfg", tmp / "tiny.weights"), InputError);
  // Too few floats for the convolution.
  WriteWeights(tmp / "truncated.weights", 20);
  try {
    DarknetDetector d(tmp / "tiny.cfg", tmp / "truncated.weights");
    FAIL() << "a truncated weights file loaded";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("truncated.weights"), std::string::npos) << e.what();
  }
}

}  // namespace HANDPOSE_TEST_FILE_ID
}  // namespace
}  // namespace handpose::gaze
