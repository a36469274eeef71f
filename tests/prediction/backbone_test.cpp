// TorchScript backbones made by Debian's python3-torch in the test: the cached features must
// equal the ones PyTorch computes on the same preprocessed input; cache hits, misses and
// invalidation (weights file, preprocessing, pixels); bad files; a trained frozen hand net.
#include <gtest/gtest.h>

#include "handpose/core/error.hpp"
#include "handpose/io/h5_file.hpp"
#include "handpose/io/npy.hpp"
#include "handpose/prediction/train.hpp"
#include "testing/testing.hpp"
#include "toy_grasps.hpp"

namespace handpose::prediction {
namespace {
namespace HANDPOSE_TEST_FILE_ID {

// Writes net_a.pt and net_b.pt (same architecture, other weights; a and b scripted and traced)
// and ref_a.npy: net_a's output on the preprocessed frames and crops of samples.h5, computed
// by PyTorch from the HDF5 bytes (h5py), independent of our resizing and preprocessing code.
const char* kScript = R"PY(
import sys, h5py, numpy as np, torch
d = sys.argv[1]
torch.manual_seed(0)
class Net(torch.nn.Module):
    def __init__(self):
        super().__init__()
        self.c1 = torch.nn.Conv2d(3, 4, 3, padding=1)
        self.c2 = torch.nn.Conv2d(4, 2, 3, stride=2)
    def forward(self, x):
        return torch.relu(self.c2(torch.relu(self.c1(x))))
a, b = Net().eval(), Net().eval()
torch.jit.script(a).save(d + '/net_a.pt')
torch.jit.trace(b, torch.zeros(1, 3, 8, 8)).save(d + '/net_b.pt')
f = h5py.File(d + '/samples.h5', 'r')
mean = torch.tensor([123.68, 116.779, 103.939]).view(1, 3, 1, 1)
out = []
for name in ['frames/image', 'frames/hand_crop']:
    x = torch.from_numpy(f[name][...]).permute(0, 3, 1, 2).float()
    x = ((x - mean) * 0.5).flip(1)   # scale 0.5, BGR
    with torch.no_grad():
        out.append(a(x).flatten(1))
np.save(d + '/ref_a.npy', torch.cat(out, 1).numpy().astype(np.float64))
open(d + '/not_torchscript.pt', 'w').write('hello')
)PY";

struct Fixture {
  testing::TempDir tmp;
  io::GraspSamples data;
  NetworkConfig config;
  Fixture() {
    testing::ToyOptions o;
    o.images = true;
    data = testing::ToyGrasps(o);
    io::WriteGraspSamples(tmp / "samples.h5", data);
    testing::WriteText(tmp / "make.py", kScript);
    const auto r = testing::RunProcess({testing::DebianPython(), (tmp / "make.py").string(), tmp.path().string()});
    EXPECT_EQ(r.exit_code, 0) << r.err;
    config = DefaultConfig(NetworkKind::kHand);
    config.backbone = "torchscript";
    config.backbone_weights = (tmp / "net_a.pt").string();
    config.image_size = 8;
    config.pixel_scale = 0.5;
    config.channel_order = "bgr";
    config.backbone_output = {2, 3, 3};
  }
};

TEST(TorchScriptBackbone, FeaturesMatchPyTorchAndTheCacheKeysAreRight) {
  HANDPOSE_REQUIRE_PYTHON_MODULE("torch");
  Fixture fx;
  const auto cache = fx.tmp / "cache.h5";
  const auto first = WarmFeatureCache(fx.config, fx.data, cache);
  EXPECT_EQ(first.misses, fx.data.size());
  EXPECT_EQ(first.hits, 0);
  EXPECT_EQ(first.feature_dims, 2 * 2 * 3 * 3);

  const auto ref = io::ReadNpy(fx.tmp / "ref_a.npy");
  ASSERT_EQ(ref.shape, (std::vector<std::size_t>{static_cast<std::size_t>(fx.data.size()), 36}));
  io::H5Reader r(cache, "handpose.feature_cache", 1);
  const auto feats = r.ReadArray<float>(first.key + "/features", {fx.data.size(), 36});
  double max_diff = 0;
  for (std::size_t i = 0; i < ref.values.size(); ++i)
    max_diff = std::max(max_diff, std::abs(ref.values[i] - static_cast<double>(feats.data[i])));
  EXPECT_LT(max_diff, 1e-4);  // float32 convolutions in two builds of the same library
  EXPECT_EQ(r.ReadAttrString(first.key, "weights_sha256").size(), 64u);

  // Second run: every frame hits.
  const auto again = WarmFeatureCache(fx.config, fx.data, cache);
  EXPECT_EQ(again.hits, fx.data.size());
  EXPECT_EQ(again.misses, 0);
  EXPECT_EQ(again.key, first.key);
  // Other weights file (traced instead of scripted, other weights): a new key, all misses.
  auto other_weights = fx.config;
  other_weights.backbone_weights = (fx.tmp / "net_b.pt").string();
  const auto b = WarmFeatureCache(other_weights, fx.data, cache);
  EXPECT_NE(b.key, first.key);
  EXPECT_EQ(b.misses, fx.data.size());
  // Same file name, new content: keyed by sha256, not by name.
  std::filesystem::copy_file(fx.tmp / "net_b.pt", fx.tmp / "net_a.pt",
                             std::filesystem::copy_options::overwrite_existing);
  const auto renamed = WarmFeatureCache(fx.config, fx.data, cache);
  EXPECT_NE(renamed.key, first.key);
  EXPECT_EQ(renamed.hits, 0);
  // Other preprocessing: all misses.
  auto other_prep = other_weights;
  other_prep.pixel_scale = 0.25;
  EXPECT_EQ(WarmFeatureCache(other_prep, fx.data, cache).misses, fx.data.size());
  // One frame's pixels changed: exactly that frame misses; both earlier groups survive.
  auto changed = fx.data;
  changed.hand_crop[5 * 8 * 8 * 3 + 7] ^= 0x55;
  const auto one = WarmFeatureCache(other_weights, changed, cache);
  EXPECT_EQ(one.misses, 1);
  EXPECT_EQ(one.hits, fx.data.size() - 1);
  EXPECT_EQ(WarmFeatureCache(other_prep, fx.data, cache).hits, fx.data.size());
}

TEST(TorchScriptBackbone, BadFilesGiveClearErrors) {
  HANDPOSE_REQUIRE_PYTHON_MODULE("torch");
  Fixture fx;
  auto c = fx.config;
  c.backbone_weights = (fx.tmp / "not_torchscript.pt").string();
  try {
    WarmFeatureCache(c, fx.data, fx.tmp / "cache.h5");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("not_torchscript.pt"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("TorchScript"), std::string::npos) << e.what();
  }
  c = fx.config;
  c.backbone = "vgg19";  // expects (512, 7, 7) per 224 px image
  ApplyBackbonePreset(c);
  try {
    WarmFeatureCache(c, fx.data, fx.tmp / "cache.h5");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("(B, 512, 7, 7)"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("(2, 2, 111, 111)"), std::string::npos) << e.what();
  }
  c = fx.config;
  c.backbone_weights = (fx.tmp / "missing.pt").string();
  EXPECT_THROW(WarmFeatureCache(c, fx.data, fx.tmp / "cache.h5"), IoError);
}

TEST(TorchScriptBackbone, TrainsAFrozenHandNetworkAndPredictsThroughTheBackbone) {
  HANDPOSE_REQUIRE_PYTHON_MODULE("torch");
  Fixture fx;
  auto c = fx.config;
  c.dense = {16, 16};
  c.epochs = 15;
  c.batch_size = 8;
  c.learning_rate = 0.05;
  TrainOptions o;
  o.config = c;
  o.out_dir = fx.tmp / "model";
  o.show_progress = false;
  o.feature_cache = fx.tmp / "cache.h5";
  const auto r = TrainNetwork(o, fx.data, &fx.data);
  EXPECT_EQ(r.feature_cache.misses, fx.data.size());
  EXPECT_LT(r.history.back().train_loss, 0.6 * r.history.front().train_loss);
  const auto model = LoadTrainedModel(o.out_dir, "last");
  PredictOptions po;
  po.feature_cache = fx.tmp / "cache.h5";
  const auto like = Predict(model, fx.data, po);
  EXPECT_DOUBLE_EQ(ScoreLikelihoods(like, fx.data).error, r.history.back().val_error);
  // The model refuses a backbone file whose content changed since training.
  std::filesystem::copy_file(fx.tmp / "net_b.pt", fx.tmp / "net_a.pt",
                             std::filesystem::copy_options::overwrite_existing);
  EXPECT_THROW(LoadTrainedModel(o.out_dir), InputError);
}

}  // namespace HANDPOSE_TEST_FILE_ID
}  // namespace
}  // namespace handpose::prediction
