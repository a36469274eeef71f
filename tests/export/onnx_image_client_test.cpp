// Hand-image and combined networks exported to ONNX with their backbone (libonnx-written,
// checker-validated) run in a real ONNX Runtime (npm onnxruntime-node) and reproduce
// lib/prediction's likelihoods (Predict, windowed) on the same frames: the small CNN trained
// with the network, and a frozen VGG-style TorchScript backbone made by Debian's python3-torch
// (BGR, scale 1/32). Tolerance 1e-5 absolute per likelihood. Backbones that do not map to a
// plain layer stack are refused with the module named.
#include <gtest/gtest.h>

#include "handpose/core/error.hpp"
#include "handpose/export/image_export.hpp"
#include "handpose/prediction/train.hpp"
#include "onnx_runtime_client.hpp"
#include "prediction/toy_grasps.hpp"

namespace handpose::exporter {
namespace {
namespace HANDPOSE_TEST_FILE_ID {

using prediction::NetworkKind;

// A VGG-style stack (conv3x3-relu x2, pool, conv-relu, pool) scripted, and two that must be
// refused: a module whose forward is not its children in order, and one with a BatchNorm.
const char* kScript = R"PY(
import sys, torch
d = sys.argv[1]
torch.manual_seed(0)
nn = torch.nn
vgg = nn.Sequential(nn.Conv2d(3, 4, 3, padding=1), nn.ReLU(inplace=True), nn.Conv2d(4, 4, 3, padding=1),
                    nn.ReLU(inplace=True), nn.MaxPool2d(2, 2), nn.Conv2d(4, 6, 3, padding=1), nn.ReLU(inplace=True),
                    nn.MaxPool2d(kernel_size=2, stride=2)).eval()
torch.jit.script(vgg).save(d + '/vgg_tiny.pt')
class Skip(nn.Module):
    def __init__(self):
        super().__init__()
        self.c1 = nn.Conv2d(3, 4, 3, padding=1)
        self.c2 = nn.Conv2d(4, 2, 3, stride=2)
    def forward(self, x):
        return torch.relu(self.c2(torch.relu(self.c1(x))))
torch.jit.script(Skip().eval()).save(d + '/functional.pt')
torch.jit.script(nn.Sequential(nn.Conv2d(3, 4, 3), nn.BatchNorm2d(4)).eval()).save(d + '/batchnorm.pt')
)PY";

// The TorchScript files, made once per test binary (python3-torch takes seconds to start).
const std::filesystem::path& ScriptDir() {
  static testing::TempDir dir;
  static const bool made = [] {
    testing::WriteText(dir / "make.py", kScript);
    const auto r = testing::RunProcess({testing::DebianPython(), (dir / "make.py").string(), dir.path().string()});
    EXPECT_EQ(r.exit_code, 0) << r.err;
    return r.exit_code == 0;
  }();
  (void)made;
  return dir.path();
}

struct Case {
  std::string name;
  NetworkKind kind;
  bool torchscript;
  bool frozen_small = false;  // the main job's setting: small CNN pre-trained, then frozen and cached
};

struct Trained {
  io::GraspSamples data;
  std::filesystem::path dir;
  Eigen::MatrixXf windowed;
  int sequence_length = 0;
};

Trained Train(const Case& c, const testing::TempDir& tmp) {
  testing::ToyOptions o;
  o.images = true;
  o.trials_per_class = 2;
  Trained t;
  t.data = testing::ToyGrasps(o);
  for (std::size_t i = 0; i < t.data.gaze_valid.size(); ++i) t.data.gaze_valid[i] = i % 7 == 3 ? 0 : 1;
  prediction::TrainOptions opt;
  opt.config = prediction::DefaultConfig(c.kind);
  auto& cfg = opt.config;
  cfg.image_size = 8;
  cfg.small_channels = {4, 3};
  cfg.sequence_length = 6;
  cfg.lstm_hidden = 8;
  cfg.dense = {12, 8};
  cfg.batch_size = 8;
  cfg.epochs = 3;
  cfg.learning_rate = 0.05;
  if (c.frozen_small) {
    cfg.backbone_training = "frozen";
    cfg.pretrain_epochs = 1;
  }
  if (c.torchscript) {
    cfg.backbone = "torchscript";
    cfg.backbone_weights = (ScriptDir() / "vgg_tiny.pt").string();
    cfg.backbone_output = {6, 2, 2};
    cfg.pixel_scale = 1.0 / 32;
    cfg.channel_order = "bgr";
  }
  opt.seed = 4;
  opt.show_progress = false;
  opt.out_dir = tmp / c.name;
  opt.feature_cache = tmp / (c.name + "_features.h5");
  prediction::TrainNetwork(opt, t.data, nullptr);
  t.dir = opt.out_dir;
  const auto model = prediction::LoadTrainedModel(t.dir, "last");
  prediction::PredictOptions po;
  po.feature_cache = opt.feature_cache;
  t.windowed = prediction::Predict(model, t.data, po);
  t.sequence_length = cfg.sequence_length;
  return t;
}

// Frames of `rows` as N x 3 x S x S float RGB (the samples hold S x S x 3 bytes).
nlohmann::json Images(const io::GraspSamples& s, const std::vector<std::uint8_t>& bytes, const std::vector<int>& rows) {
  const int side = s.image_height;
  std::vector<float> data;
  for (int r : rows)
    for (int ch = 0; ch < 3; ++ch)
      for (int y = 0; y < side; ++y)
        for (int x = 0; x < side; ++x)
          data.push_back(bytes[((static_cast<std::size_t>(r) * side + y) * side + x) * 3 + ch]);
  return {{"dims", {static_cast<int>(rows.size()), 3, side, side}}, {"data", data}};
}

class OnnxImage : public ::testing::TestWithParam<Case> {};

TEST_P(OnnxImage, OnnxRuntimeMatchesLibtorch) {
  REQUIRE_ONNXRUNTIME_NODE();
  const Case& c = GetParam();
  testing::TempDir tmp;
  if (c.torchscript) {
    HANDPOSE_REQUIRE_PYTHON_MODULE("torch");
    ASSERT_TRUE(std::filesystem::exists(ScriptDir() / "vgg_tiny.pt"));
  }
  const Trained t = Train(c, tmp);
  const ImageNetworkWeights w = ReadImageNetwork(t.dir, "last");
  EXPECT_EQ(w.layers.size(), c.torchscript ? 8u : 6u);
  EXPECT_EQ(w.features_per_image, c.torchscript ? 6 * 2 * 2 : 3 * 2 * 2);
  const OnnxReport report = WriteOnnxImageNetwork(w, tmp / "net.onnx");
  EXPECT_EQ(report.opset, 13);
  const bool seq = prediction::UsesSequence(c.kind);
  const int L = t.sequence_length;
  // Every frame (hand); frames with a full window of L gaze samples (combined).
  std::vector<int> rows;
  for (int i = 0; i < static_cast<int>(t.data.size()); ++i)
    if (!seq || (i >= L - 1 && t.data.trial[static_cast<std::size_t>(i)] == t.data.trial[static_cast<std::size_t>(i - L + 1)]))
      rows.push_back(i);
  ASSERT_GT(rows.size(), 10u);
  nlohmann::json inputs = {{"frame", Images(t.data, t.data.image, rows)}, {"crop", Images(t.data, t.data.hand_crop, rows)}};
  if (seq) {
    std::vector<float> x;
    for (int r : rows)
      for (int i = r - L + 1; i <= r; ++i) {
        const bool valid = t.data.gaze_valid[static_cast<std::size_t>(i)] != 0;
        x.push_back(valid ? t.data.gaze_rel(i, 0) : 1e6f);  // invalid samples must be ignored
        x.push_back(valid ? t.data.gaze_rel(i, 1) : 1e6f);
        x.push_back(valid ? 1.0f : 0.0f);
      }
    const auto layers = static_cast<int>(w.sequence->lstm.size()), H = w.sequence->lstm[0].hidden;
    const std::vector<float> zeros(static_cast<std::size_t>(layers) * rows.size() * static_cast<std::size_t>(H), 0.0f);
    inputs["x"] = {{"dims", {static_cast<int>(rows.size()), L, 3}}, {"data", x}};
    inputs["h0"] = inputs["c0"] = {{"dims", {layers, static_cast<int>(rows.size()), H}}, {"data", zeros}};
  }
  const nlohmann::json out = RunOrt(tmp / "net.onnx", inputs, tmp);
  ASSERT_TRUE(out.contains("likelihoods")) << out.dump().substr(0, 300);
  const auto like = out["likelihoods"]["data"].get<std::vector<float>>();
  const auto C = static_cast<std::size_t>(t.windowed.cols());
  ASSERT_EQ(like.size(), rows.size() * C);
  double worst = 0;
  for (std::size_t k = 0; k < rows.size(); ++k)
    for (std::size_t j = 0; j < C; ++j) {
      const double want = t.windowed(rows[k], static_cast<Eigen::Index>(j));
      worst = std::max(worst, std::abs(like[k * C + j] - want));
      EXPECT_NEAR(like[k * C + j], want, 1e-5) << "frame " << rows[k] << " class " << j;
    }
  // The check is not vacuous: the likelihoods vary between frames.
  EXPECT_GT((t.windowed.rowwise() - t.windowed.colwise().mean()).cwiseAbs().maxCoeff(), 1e-3);
  std::cout << c.name << " (" << w.backbone << "): " << rows.size() << " frames, max |ONNX Runtime - libtorch| " << worst
            << ", " << report.bytes << " bytes\n";
}

INSTANTIATE_TEST_SUITE_P(Networks, OnnxImage,
                         ::testing::Values(Case{"hand_small", NetworkKind::kHand, false},
                                           Case{"combined_small", NetworkKind::kCombined, false},
                                           Case{"combined_small_frozen", NetworkKind::kCombined, false, true},
                                           Case{"hand_vgg_torchscript", NetworkKind::kHand, true}),
                         [](const auto& info) { return info.param.name; });

TEST(OnnxImage, BackbonesThatDoNotMapAreRefusedNamingTheModule) {
  HANDPOSE_REQUIRE_PYTHON_MODULE("torch");
  const std::filesystem::path tmp = ScriptDir();
  EXPECT_EQ(MapTorchScriptBackbone(tmp / "vgg_tiny.pt", 8).size(), 8u);
  const auto message = [&](const std::string& file) {
    try {
      MapTorchScriptBackbone(tmp / file, 8);
    } catch (const handpose::Error& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  const std::string functional = message("functional.pt");
  EXPECT_NE(functional.find("forward is not the sequence of its modules (c1, c2)"), std::string::npos) << functional;
  const std::string batchnorm = message("batchnorm.pt");
  EXPECT_NE(batchnorm.find("module '1' is a BatchNorm2d"), std::string::npos) << batchnorm;
  EXPECT_NE(message("missing.pt").find("missing.pt"), std::string::npos);
}

}  // namespace HANDPOSE_TEST_FILE_ID
}  // namespace
}  // namespace handpose::exporter
