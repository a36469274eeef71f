// Shared by the grasp export tests: tiny gaze and VR networks trained by lib/prediction on
// the toy grasp set (tests/prediction/toy_grasps.hpp; some gaze frames marked invalid), the
// model folder, and libtorch's own likelihoods on the same samples (Predict, windowed and
// streaming) as the reference every exported form is compared with.
#pragma once

#include <cmath>
#include <map>
#include <memory>

#include "handpose/prediction/train.hpp"
#include "handpose/prediction/weights.hpp"
#include "prediction/toy_grasps.hpp"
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

}  // namespace handpose::exporter::test
