// Training of every network kind on a separable toy set (the loss must fall and the error
// drop well below chance), determinism, exact resume, the streaming LSTM against the
// windowed one, the frozen small backbone's feature cache, and bad-input errors.
#include "handpose/prediction/train.hpp"

#include <gtest/gtest.h>

#include "handpose/core/error.hpp"
#include "testing/testing.hpp"
#include "toy_grasps.hpp"

namespace handpose::prediction {
namespace {
namespace HANDPOSE_TEST_FILE_ID {

NetworkConfig TinyConfig(NetworkKind kind) {
  NetworkConfig c = DefaultConfig(kind);
  c.sequence_length = 6;
  c.lstm_hidden = 12;
  c.dense = {16, 16};
  c.image_size = 8;
  c.small_channels = {4};
  c.pixel_scale = 1.0 / 64;
  c.batch_size = 8;
  c.epochs = 12;
  c.learning_rate = 0.05;  // toy data: faster than the thesis rates
  c.pretrain_epochs = 4;
  return c;
}

testing::ToyOptions ToyFor(NetworkKind kind) {
  testing::ToyOptions o;
  o.images = UsesImages(kind);
  o.vr = kind == NetworkKind::kVrHand || kind == NetworkKind::kVrGaze || kind == NetworkKind::kVrCombined;
  o.gaze = !o.vr;
  return o;
}

TrainOptions Options(const NetworkConfig& c, const std::filesystem::path& out) {
  TrainOptions t;
  t.config = c;
  t.out_dir = out;
  t.seed = 3;
  t.show_progress = false;
  return t;
}

PredictOptions StreamingOptions() {
  PredictOptions p;
  p.streaming = true;
  return p;
}

class EveryKind : public ::testing::TestWithParam<NetworkKind> {};

TEST_P(EveryKind, LossFallsAndErrorBeatsChance) {
  const NetworkKind kind = GetParam();
  testing::TempDir tmp;
  const auto data = testing::ToyGrasps(ToyFor(kind));
  const auto result = TrainNetwork(Options(TinyConfig(kind), tmp / "model"), data, &data);
  ASSERT_EQ(result.history.size(), 12u);
  EXPECT_LT(result.history.back().train_loss, 0.6 * result.history.front().train_loss);
  // Chance error with 3 classes is 2/3; a majority-idle guess gets 1/2 of these frames wrong.
  EXPECT_LT(result.history.back().val_error, 0.25) << NetworkName(kind);

  const auto model = LoadTrainedModel(tmp / "model", "last");
  const auto like = Predict(model, data);
  ASSERT_EQ(like.rows(), data.size());
  ASSERT_EQ(like.cols(), 3);
  for (Eigen::Index r = 0; r < like.rows(); ++r) EXPECT_NEAR(like.row(r).sum(), 1.0f, 1e-5f);
  // Predict on the last checkpoint reproduces the loop's own validation error.
  EXPECT_DOUBLE_EQ(ScoreLikelihoods(like, data).error, result.history.back().val_error);
  EXPECT_TRUE(std::filesystem::exists(tmp / "model" / "log.csv"));
  EXPECT_TRUE(std::filesystem::exists(tmp / "model" / "best.pt"));
}

INSTANTIATE_TEST_SUITE_P(Kinds, EveryKind,
                         ::testing::Values(NetworkKind::kHand, NetworkKind::kGaze, NetworkKind::kCombined,
                                           NetworkKind::kVrHand, NetworkKind::kVrGaze, NetworkKind::kVrCombined),
                         [](const auto& info) {
                           auto name = NetworkName(info.param);
                           std::erase(name, '-');
                           return name;
                         });

TEST(Train, SameSeedSameWeightsOtherSeedOtherWeights) {
  testing::TempDir tmp;
  const auto data = testing::ToyGrasps(ToyFor(NetworkKind::kCombined));
  auto c = TinyConfig(NetworkKind::kCombined);
  c.epochs = 3;
  auto a = Options(c, tmp / "a"), b = Options(c, tmp / "b"), d = Options(c, tmp / "d");
  a.threads = b.threads = d.threads = 2;
  d.seed = 4;
  TrainNetwork(a, data, nullptr);
  TrainNetwork(b, data, nullptr);
  TrainNetwork(d, data, nullptr);
  const auto la = Predict(LoadTrainedModel(tmp / "a", "last"), data);
  const auto lb = Predict(LoadTrainedModel(tmp / "b", "last"), data);
  const auto ld = Predict(LoadTrainedModel(tmp / "d", "last"), data);
  EXPECT_EQ((la - lb).cwiseAbs().maxCoeff(), 0.0f);
  EXPECT_GT((la - ld).cwiseAbs().maxCoeff(), 1e-4f);
  EXPECT_EQ(testing::ReadText(tmp / "a" / "last.pt").size(), testing::ReadText(tmp / "b" / "last.pt").size());
}

TEST(Train, ResumeAfterInterruptInEpochTwoIsExact) {
  testing::TempDir tmp;
  const auto data = testing::ToyGrasps(ToyFor(NetworkKind::kGaze));
  auto c = TinyConfig(NetworkKind::kGaze);
  c.epochs = 4;
  const std::int64_t batches_per_epoch = (data.size() + c.batch_size - 1) / c.batch_size;
  TrainNetwork(Options(c, tmp / "full"), data, &data);

  auto first = Options(c, tmp / "resumed");
  first.interrupt_after_batches = batches_per_epoch + 3;  // inside epoch 2
  EXPECT_THROW(TrainNetwork(first, data, &data), Interrupted);
  EXPECT_TRUE(std::filesystem::exists(tmp / "resumed" / "last.pt"));  // epoch 1 was kept
  auto second = Options(c, tmp / "resumed");
  second.resume = true;
  const auto r = TrainNetwork(second, data, &data);
  EXPECT_TRUE(r.resumed);
  ASSERT_EQ(r.history.size(), 4u);

  const auto full = Predict(LoadTrainedModel(tmp / "full", "last"), data);
  const auto resumed = Predict(LoadTrainedModel(tmp / "resumed", "last"), data);
  EXPECT_EQ((full - resumed).cwiseAbs().maxCoeff(), 0.0f);
  // The per-epoch log matches too (training loss of the interrupted epoch included).
  const auto log_full = testing::ReadText(tmp / "full" / "log.csv");
  const auto log_resumed = testing::ReadText(tmp / "resumed" / "log.csv");
  auto losses = [](const std::string& csv) {
    std::vector<std::string> out;
    std::istringstream in(csv);
    std::string line;
    std::getline(in, line);
    while (std::getline(in, line)) out.push_back(line.substr(0, line.find(',', line.find(',') + 1)));
    return out;
  };
  EXPECT_EQ(losses(log_full), losses(log_resumed));

  // A finished run resumed again does nothing and keeps its weights.
  second.resume = true;
  TrainNetwork(second, data, &data);
  EXPECT_EQ((full - Predict(LoadTrainedModel(tmp / "resumed", "last"), data)).cwiseAbs().maxCoeff(), 0.0f);
  // Resuming with other settings is refused.
  auto other = second;
  other.config.lstm_hidden = 5;
  EXPECT_THROW(TrainNetwork(other, data, &data), ConfigError);
}

TEST(Streaming, EqualsWindowedWhenTheWindowCoversTheTrial) {
  testing::TempDir tmp;
  const auto data = testing::ToyGrasps(ToyFor(NetworkKind::kVrCombined));
  auto c = TinyConfig(NetworkKind::kVrCombined);
  c.epochs = 3;
  c.sequence_length = 16;  // = trial length
  TrainNetwork(Options(c, tmp / "m"), data, nullptr);
  const auto model = LoadTrainedModel(tmp / "m", "last");
  const auto cmp = CompareStreaming(model, data);
  EXPECT_LT(cmp.max_abs_diff, 1e-5);
  EXPECT_EQ(cmp.argmax_agreement, 1.0);
  EXPECT_EQ(cmp.windowed.error, cmp.streaming.error);
  const auto streamed = Predict(model, data, StreamingOptions());
  EXPECT_LT((streamed - Predict(model, data)).cwiseAbs().maxCoeff(), 1e-5f);
}

// Mixed window lengths in one batch run right-padded and unpacked; a one-row batch has no
// padding, so it is the plain LSTM over that frame's window. Taking the output at the batch's
// last step instead of each row's own would put padding into short windows: differences ~0.1.
TEST(Windowed, PaddedBatchesEqualOneRowBatches) {
  testing::TempDir tmp;
  const auto data = testing::ToyGrasps(ToyFor(NetworkKind::kGaze));
  auto c = TinyConfig(NetworkKind::kGaze);
  c.epochs = 2;
  c.sequence_length = 6;  // trials are longer: windows of 1..6 rows
  TrainNetwork(Options(c, tmp / "m"), data, nullptr);
  const auto model = LoadTrainedModel(tmp / "m", "last");
  PredictOptions one_row;
  one_row.batch_size = 1;
  const auto batched = Predict(model, data);
  const auto single = Predict(model, data, one_row);
  EXPECT_LT((batched - single).cwiseAbs().maxCoeff(), 1e-5f);
  EXPECT_GT(single.cwiseAbs().minCoeff(), 0.0f);  // likelihoods, not an empty or zero result
}

TEST(Streaming, ReportsTheDifferenceForShortWindows) {
  testing::TempDir tmp;
  const auto data = testing::ToyGrasps(ToyFor(NetworkKind::kGaze));
  auto c = TinyConfig(NetworkKind::kGaze);
  c.epochs = 4;
  c.sequence_length = 3;
  TrainNetwork(Options(c, tmp / "m"), data, nullptr);
  const auto model = LoadTrainedModel(tmp / "m", "last");
  const auto cmp = CompareStreaming(model, data);
  const auto windowed = ScoreLikelihoods(Predict(model, data), data);
  const auto streaming = ScoreLikelihoods(Predict(model, data, StreamingOptions()), data);
  EXPECT_EQ(cmp.windowed.error, windowed.error);
  EXPECT_EQ(cmp.streaming.error, streaming.error);
  EXPECT_GT(cmp.max_abs_diff, 1e-6);  // state beyond L frames changes the output
  EXPECT_GE(cmp.max_abs_diff, cmp.mean_abs_diff);
  EXPECT_GT(cmp.argmax_agreement, 0.0);
  EXPECT_LE(cmp.argmax_agreement, 1.0);
}

TEST(Train, FrozenSmallBackboneCachesItsFeatures) {
  testing::TempDir tmp;
  const auto data = testing::ToyGrasps(ToyFor(NetworkKind::kHand));
  auto c = TinyConfig(NetworkKind::kHand);
  c.backbone_training = "frozen";
  c.epochs = 6;
  auto o = Options(c, tmp / "a");
  o.feature_cache = tmp / "features.h5";
  const auto first = TrainNetwork(o, data, &data);
  EXPECT_EQ(first.feature_cache.misses, data.size());
  EXPECT_EQ(first.feature_cache.hits, 0);
  EXPECT_LT(first.history.back().val_error, 0.25);
  // Same seed, same training folds: the pre-trained backbone is the same, so every frame hits.
  o.out_dir = tmp / "b";
  const auto second = TrainNetwork(o, data, &data);
  EXPECT_EQ(second.feature_cache.hits, data.size());
  EXPECT_EQ(second.feature_cache.misses, 0);
  // Another seed pre-trains another backbone: a different key, all misses.
  o.out_dir = tmp / "c";
  o.seed = 11;
  const auto third = TrainNetwork(o, data, &data);
  EXPECT_NE(third.feature_cache.key, first.feature_cache.key);
  EXPECT_EQ(third.feature_cache.misses, data.size());
  const auto like = Predict(LoadTrainedModel(tmp / "c"), data);
  EXPECT_EQ(like.rows(), data.size());
}

template <typename E>
void ExpectError(const std::function<void()>& f, const std::string& part) {
  testing::ExpectError<E>(f, {part});
}

TEST(Train, BadInputsGiveClearErrors) {
  testing::TempDir tmp;
  const auto c = TinyConfig(NetworkKind::kGaze);
  auto data = testing::ToyGrasps(ToyFor(NetworkKind::kGaze));
  // A class missing from the training folds.
  auto missing = data;
  missing.class_names.push_back("grasp3");
  ExpectError<InputError>([&] { TrainNetwork(Options(c, tmp / "m"), missing, nullptr); }, "class 3 'grasp3'");
  // Trials shorter than the window.
  auto long_window = c;
  long_window.sequence_length = 40;
  ExpectError<InputError>([&] { TrainNetwork(Options(long_window, tmp / "m"), data, nullptr); },
                          "sequence_length = 40");
  // NaN gaze marked valid.
  auto nan = data;
  nan.gaze_rel(5, 1) = std::numeric_limits<float>::quiet_NaN();
  ExpectError<InputError>([&] { TrainNetwork(Options(c, tmp / "m"), nan, nullptr); }, "/frames/gaze_rel row 5");
  // The network's inputs are absent.
  ExpectError<InputError>([&] { TrainNetwork(Options(TinyConfig(NetworkKind::kVrGaze), tmp / "m"), data, nullptr); },
                          "/frames/vr_hand");
  ExpectError<InputError>([&] { TrainNetwork(Options(TinyConfig(NetworkKind::kHand), tmp / "m"), data, nullptr); },
                          "no images");
  // Bad configuration values.
  auto bad = c;
  bad.backbone = "resnet";
  ExpectError<ConfigError>([&] { TrainNetwork(Options(bad, tmp / "m"), data, nullptr); }, "backbone");
  ExpectError<ConfigError>([] { ParseNetworkKind("lstm"); }, "'lstm'");
  ExpectError<ConfigError>([] { ParseConfigToml("network = \"gaze\"\nepochz = 3\n", "x.toml"); }, "'epochz'");
  ExpectError<IoError>([&] { LoadTrainedModel(tmp / "nothing"); }, "model.json");
}

TEST(Config, TomlRoundTripAndPresets) {
  auto c = DefaultConfig(NetworkKind::kCombined);
  EXPECT_DOUBLE_EQ(c.learning_rate, 1e-3);
  EXPECT_DOUBLE_EQ(DefaultConfig(NetworkKind::kHand).learning_rate, 1e-4);
  EXPECT_DOUBLE_EQ(DefaultConfig(NetworkKind::kGaze).learning_rate, 1e-2);
  c.dense = {7, 5, 3};
  c.learning_rate = 0.1 + 0.2;  // not exactly representable as a short decimal
  c.backbone_output = {4, 2, 2};
  const auto back = ParseConfigToml(ToToml(c), "mem");
  EXPECT_EQ(ToToml(back), ToToml(c));
  EXPECT_EQ(back.learning_rate, c.learning_rate);
  c.backbone = "vgg19";
  ApplyBackbonePreset(c);
  EXPECT_EQ(c.image_size, 224);
  EXPECT_EQ(c.channel_order, "bgr");
  EXPECT_EQ(c.backbone_output, (std::vector<std::int64_t>{512, 7, 7}));
  // Every shipped config parses, and the files agree with the thesis defaults where set.
  for (const char* name : {"hand", "gaze", "combined", "vr-hand", "vr-gaze", "vr-combined", "gaze-task",
                           "combined-task", "hand-task"}) {
    const auto path = testing::SourceDir() / "configs" / "train" / (std::string(name) + ".toml");
    SCOPED_TRACE(path.string());
    const auto cfg = LoadConfigFile(path);
    EXPECT_EQ(cfg.epochs, 40);
    EXPECT_EQ(cfg.batch_size, 32);
    EXPECT_DOUBLE_EQ(cfg.idle_weight, 0.2);
    EXPECT_DOUBLE_EQ(cfg.momentum, 0.9);
    EXPECT_DOUBLE_EQ(cfg.lr_decay, 1e-6);
  }
  EXPECT_EQ(LoadConfigFile(testing::SourceDir() / "configs/train/gaze-task.toml").sequence_length, 13);
  EXPECT_DOUBLE_EQ(LoadConfigFile(testing::SourceDir() / "configs/train/combined-task.toml").learning_rate, 1e-4);
}

}  // namespace HANDPOSE_TEST_FILE_ID
}  // namespace
}  // namespace handpose::prediction
