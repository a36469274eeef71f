// Shared by the grasp export tests: tiny gaze and VR networks trained by lib/prediction on
// the toy grasp set (tests/prediction/toy_grasps.hpp; some gaze frames marked invalid), the
// model folder, and libtorch's own likelihoods on the same samples (Predict, windowed and
// streaming) as the reference every exported form is compared with.
#pragma once

#include <cmath>
#include <functional>
#include <map>
#include <memory>

#include "handpose/prediction/train.hpp"
#include "handpose/prediction/weights.hpp"
#include "prediction/toy_grasps.hpp"
#include <gtest/gtest.h>

#include "testing/testing.hpp"

namespace handpose::exporter::test {

struct TrainedGrasp {
  io::GraspSamples data;
  std::filesystem::path dir;
  prediction::TrainedModel model;
  prediction::SequenceNetworkWeights weights;
  Eigen::MatrixXf windowed, streaming;  // N x C, libtorch
};

inline const TrainedGrasp& GetTrainedGrasp(prediction::NetworkKind kind) {
  static testing::TempDir root;
  static std::map<prediction::NetworkKind, std::unique_ptr<TrainedGrasp>> cache;
  auto& slot = cache[kind];
  if (!slot) {
    testing::ToyOptions o;
    o.vr = kind != prediction::NetworkKind::kGaze;
    o.gaze = !o.vr;
    o.trials_per_class = 2;
    auto data = testing::ToyGrasps(o);
    if (o.gaze)
      for (std::size_t i = 0; i < data.gaze_valid.size(); ++i) data.gaze_valid[i] = i % 7 == 3 ? 0 : 1;
    prediction::TrainOptions t;
    t.config = prediction::DefaultConfig(kind);
    t.config.sequence_length = 6;  // trials have 16 frames: windowed and streaming differ
    t.config.lstm_hidden = 12;
    t.config.lstm_layers = kind == prediction::NetworkKind::kVrCombined ? 2 : 1;
    t.config.dense = {16, 8};
    t.config.batch_size = 8;
    t.config.epochs = 6;
    t.config.learning_rate = 0.05;
    t.seed = 5;
    t.show_progress = false;
    t.out_dir = root / prediction::NetworkName(kind);
    prediction::TrainNetwork(t, data, nullptr);
    auto model = prediction::LoadTrainedModel(t.out_dir, "last");
    auto weights = prediction::ExtractSequenceWeights(model);
    const Eigen::MatrixXf windowed = prediction::Predict(model, data);
    prediction::PredictOptions streaming;
    streaming.streaming = true;
    const Eigen::MatrixXf stream = prediction::Predict(model, data, streaming);
    slot.reset(new TrainedGrasp{std::move(data), t.out_dir, model, std::move(weights), windowed, stream});
  }
  return *slot;
}

// Raw per-frame channels in the model's order (N x D); gaze frames without a valid sample
// get `invalid_fill` in x and y (the exported forms must ignore it).
inline Eigen::MatrixXf RawChannels(const TrainedGrasp& t, float invalid_fill) {
  const auto& s = t.data;
  const auto n = static_cast<Eigen::Index>(s.size());
  if (t.weights.kind == prediction::NetworkKind::kGaze) {
    Eigen::MatrixXf x(n, 3);
    for (Eigen::Index i = 0; i < n; ++i) {
      const bool valid = s.gaze_valid[static_cast<std::size_t>(i)] != 0;
      x(i, 0) = valid ? s.gaze_rel(i, 0) : invalid_fill;
      x(i, 1) = valid ? s.gaze_rel(i, 1) : invalid_fill;
      x(i, 2) = valid ? 1.0f : 0.0f;
    }
    return x;
  }
  const bool hand = t.weights.kind != prediction::NetworkKind::kVrGaze;
  const bool gaze = t.weights.kind != prediction::NetworkKind::kVrHand;
  Eigen::MatrixXf x(n, (hand ? io::kVrHandDims : 0) + (gaze ? 3 : 0));
  for (Eigen::Index i = 0; i < n; ++i) {
    int k = 0;
    if (hand)
      for (int d = 0; d < io::kVrHandDims; ++d) x(i, k++) = s.vr_hand(i, d);
    if (gaze)
      for (int d = 0; d < 3; ++d) x(i, k++) = s.vr_gaze(i, d);
  }
  return x;
}

// First frame of each trial (the data are grouped by trial).
inline std::vector<int> TrialStarts(const io::GraspSamples& s) {
  std::vector<int> starts;
  for (std::size_t i = 0; i < s.trial.size(); ++i)
    if (i == 0 || s.trial[i] != s.trial[i - 1]) starts.push_back(static_cast<int>(i));
  starts.push_back(static_cast<int>(s.trial.size()));
  return starts;
}

// An exported network run outside libtorch (ONNX Runtime, a reloaded TorchScript module):
// x (N x T x D raw channels), h0, c0 (layers x N x H) -> likelihoods (N x C),
// step_likelihoods (N x T x C), h_n, c_n; all row-major float.
struct Tensor {
  std::vector<std::int64_t> dims;
  std::vector<float> data;
};
struct ExportedOutputs {
  Tensor likelihoods, step_likelihoods, h_n, c_n;
};
using ExportedRunner = std::function<ExportedOutputs(const Tensor& x, const Tensor& h0, const Tensor& c0)>;

// Three calls, each compared with libtorch: (1) the first half of every trial from zero
// states: step likelihoods = streaming, last = streaming at the half; (2) the second halves
// from (1)'s h_n, c_n: the state carried across calls = streaming; (3) every full window
// (L frames) from zero states = the trained windowed model. Returns the largest difference.
inline double CheckExported(const TrainedGrasp& t, float invalid_fill, const ExportedRunner& run, double tol) {
  const Eigen::MatrixXf x = RawChannels(t, invalid_fill);
  const auto starts = TrialStarts(t.data);
  const auto trials = static_cast<std::int64_t>(starts.size() - 1);
  const std::int64_t len = starts[1] - starts[0], half = len / 2, D = x.cols();
  const std::int64_t layers = static_cast<std::int64_t>(t.weights.lstm.size()), H = t.weights.lstm[0].hidden;
  const std::int64_t C = static_cast<std::int64_t>(t.weights.class_names.size()), L = t.weights.sequence_length;
  for (std::int64_t k = 0; k < trials; ++k) EXPECT_EQ(starts[k + 1] - starts[k], len) << "toy trials of one length";
  double worst = 0;
  auto check = [&](float got, float want, const std::string& what) {
    worst = std::max(worst, static_cast<double>(std::abs(got - want)));
    EXPECT_NEAR(got, want, tol) << what;
  };
  auto sequences = [&](const std::vector<std::pair<int, int>>& ranges) {  // [begin, end) rows
    Tensor b;
    const auto T = static_cast<std::int64_t>(ranges[0].second - ranges[0].first);
    b.dims = {static_cast<std::int64_t>(ranges.size()), T, D};
    for (const auto& [begin, end] : ranges)
      for (int i = begin; i < end; ++i)
        for (std::int64_t d = 0; d < D; ++d) b.data.push_back(x(i, d));
    return b;
  };
  const Tensor zeros{{layers, trials, H}, std::vector<float>(static_cast<std::size_t>(layers * trials * H), 0.0f)};
  for (int part = 0; part < 2; ++part) {
    std::vector<std::pair<int, int>> ranges;
    for (std::int64_t k = 0; k < trials; ++k)
      ranges.emplace_back(starts[k] + static_cast<int>(part * half), starts[k] + static_cast<int>(part == 0 ? half : len));
    static ExportedOutputs first;
    const ExportedOutputs out = part == 0 ? run(sequences(ranges), zeros, zeros) : run(sequences(ranges), first.h_n, first.c_n);
    if (part == 0) first = out;
    const std::int64_t T = ranges[0].second - ranges[0].first;
    EXPECT_EQ(out.step_likelihoods.dims, (std::vector<std::int64_t>{trials, T, C}));
    EXPECT_EQ(out.h_n.dims, (std::vector<std::int64_t>{layers, trials, H}));
    if (out.step_likelihoods.data.size() != static_cast<std::size_t>(trials * T * C)) return 1e9;
    for (std::int64_t k = 0; k < trials; ++k)
      for (std::int64_t s = 0; s < T; ++s)
        for (std::int64_t c = 0; c < C; ++c) {
          const int row = ranges[static_cast<std::size_t>(k)].first + static_cast<int>(s);
          check(out.step_likelihoods.data[static_cast<std::size_t>((k * T + s) * C + c)], t.streaming(row, c),
                "part " + std::to_string(part) + " frame " + std::to_string(row));
          if (s == T - 1) check(out.likelihoods.data[static_cast<std::size_t>(k * C + c)], t.streaming(row, c), "last step");
        }
  }
  std::vector<std::pair<int, int>> windows;
  for (std::int64_t k = 0; k < trials; ++k)
    for (int end = starts[k] + static_cast<int>(L); end <= starts[k + 1]; ++end) windows.emplace_back(end - static_cast<int>(L), end);
  const auto n = static_cast<std::int64_t>(windows.size());
  const Tensor wz{{layers, n, H}, std::vector<float>(static_cast<std::size_t>(layers * n * H), 0.0f)};
  const ExportedOutputs out = run(sequences(windows), wz, wz);
  EXPECT_EQ(out.likelihoods.dims, (std::vector<std::int64_t>{n, C}));
  if (out.likelihoods.data.size() != static_cast<std::size_t>(n * C)) return 1e9;
  for (std::int64_t w = 0; w < n; ++w)
    for (std::int64_t c = 0; c < C; ++c)
      check(out.likelihoods.data[static_cast<std::size_t>(w * C + c)], t.windowed(windows[static_cast<std::size_t>(w)].second - 1, c),
            "window ending at frame " + std::to_string(windows[static_cast<std::size_t>(w)].second - 1));
  return worst;
}

}  // namespace handpose::exporter::test
