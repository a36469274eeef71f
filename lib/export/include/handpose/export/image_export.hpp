// ONNX export of the networks with an image branch (thesis §6.5.1, lib/prediction): the hand
// image network (full frame and hand crop through one shared backbone, concatenated, then the
// dense head) and the combined network (the same plus the gaze LSTM branch), backbone included:
// the small CNN (trained with the network, or pre-trained and frozen) or a frozen TorchScript
// backbone (vgg19 / torchscript) whose modules are mapped to Conv / Relu / MaxPool / Flatten.
// Pixel preprocessing (mean subtraction, scale, RGB -> BGR) is in the graph; resizing to the
// model's image size is the caller's (docs/runtime-format.md, "ONNX").
#pragma once

#include <array>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "handpose/export/onnx_export.hpp"
#include "handpose/prediction/weights.hpp"

namespace handpose::exporter {

struct BackboneLayer {
  enum class Kind { kConv, kRelu, kMaxPool, kFlatten };
  Kind kind = Kind::kRelu;
  std::string path;  // where it came from ("body.0", "features.3", ...)
  // Conv: weight out x in x kh x kw (row-major), bias out (zeros when the module has none).
  int in = 0, out = 0;
  std::array<std::int64_t, 2> kernel{}, stride{1, 1}, padding{0, 0}, dilation{1, 1};
  bool ceil_mode = false;  // max pool
  std::vector<float> weight, bias;
};

struct ImageNetworkWeights {
  prediction::NetworkKind kind = prediction::NetworkKind::kHand;
  std::vector<std::string> class_names;
  int image_size = 0;
  std::array<double, 3> pixel_mean_rgb{};
  double pixel_scale = 1.0;
  bool bgr = false;
  std::string backbone;  // "small (trained with the network)", "small-pretrained", "torchscript:<file>"
  std::vector<BackboneLayer> layers;  // applied to each image; output flattened
  std::int64_t features_per_image = 0;
  std::optional<prediction::SequenceNetworkWeights> sequence;  // combined: the LSTM branch (its head unused)
  std::vector<prediction::DenseLayerWeights> head;  // on [frame features, crop features(, LSTM h)]
};

// Reads a handpose-train model folder of a hand or combined network (model.json, the
// checkpoint, backbone.pt or the TorchScript backbone file). InputError naming the file for
// anything inconsistent; UsageError for other networks; Error naming the module path and type
// for a TorchScript backbone that is not a plain stack of Conv2d / ReLU / MaxPool2d / Flatten /
// Dropout / Identity modules (containers are walked in registration order; the mapped stack is
// checked against the module's own forward).
ImageNetworkWeights ReadImageNetwork(const std::filesystem::path& model_dir, const std::string& checkpoint = "best");

// Maps a TorchScript file's modules (recursively, in registration order) to layers and checks
// them against the module's forward on a random image_size x image_size batch.
std::vector<BackboneLayer> MapTorchScriptBackbone(const std::filesystem::path& file, int image_size);

// Inputs `frame`, `crop` (N x 3 x S x S float, RGB values 0..255, resized to S = image_size);
// combined also `x` (N x T x 3 raw gaze channels), `h0`, `c0` (layers x N x H). Outputs
// `likelihoods` (N x C); combined also `h_n`, `c_n`. Validated with onnx::checker.
OnnxReport WriteOnnxImageNetwork(const ImageNetworkWeights& weights, const std::filesystem::path& path);

}  // namespace handpose::exporter
