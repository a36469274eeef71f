// Plain copies of a trained sequence network's parameters and input preprocessing (the gaze
// and VR networks: LSTM -> dense head -> softmax, docs/prediction.md), for exporters that
// write them without libtorch (runtime file, ONNX, TorchScript). Matrices are row-major
// float32 exactly as libtorch holds them; LSTM gates in PyTorch's order i, f, g, o.
#pragma once

#include <string>
#include <vector>

#include "handpose/prediction/config.hpp"
#include "handpose/prediction/train.hpp"

namespace handpose::prediction {

struct LstmLayerWeights {
  int input = 0, hidden = 0;
  std::vector<float> w_ih;  // 4H x input
  std::vector<float> w_hh;  // 4H x H
  std::vector<float> b_ih, b_hh;  // 4H each
};

struct DenseLayerWeights {
  int input = 0, output = 0;
  std::vector<float> weight;  // output x input
  std::vector<float> bias;    // output
};

struct SequenceNetworkWeights {
  NetworkKind kind = NetworkKind::kGaze;
  int sequence_length = 0;  // L: the window of the trained (windowed) model
  std::vector<std::string> class_names;    // index 0 = idle
  std::vector<std::string> channel_names;  // raw per-frame input channels
  std::vector<float> mean, stddev;         // z = (x - mean) / stddev per channel
  int valid_channel = -1;  // gaze: channel 2; a frame with 0 there enters the LSTM as all zeros
  std::vector<LstmLayerWeights> lstm;      // layer 0 first
  std::vector<DenseLayerWeights> head;     // ReLU after every layer but the last (logits)
};

// The weights of a gaze / vr-* network; UsageError for networks with an image branch.
SequenceNetworkWeights ExtractSequenceWeights(const TrainedModel& model);

}  // namespace handpose::prediction
