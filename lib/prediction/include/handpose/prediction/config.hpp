// Architecture and training settings of the grasp-prediction networks (thesis §6.5, §7.2).
// One flat TOML table whose keys are handpose-train's option names (configs/train/*.toml,
// the model folder's config.toml); defaults are the thesis settings (docs/prediction.md).
// No libtorch here: this header is included by modules that do not link torch.
#pragma once

#include <array>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

namespace handpose::prediction {

enum class NetworkKind { kHand, kGaze, kCombined, kVrHand, kVrGaze, kVrCombined };

NetworkKind ParseNetworkKind(const std::string& name);  // "hand", "vr-gaze", ...; ConfigError
std::string NetworkName(NetworkKind kind);
bool UsesImages(NetworkKind kind);    // hand, combined
bool UsesSequence(NetworkKind kind);  // everything but hand

struct NetworkConfig {
  NetworkKind kind = NetworkKind::kGaze;

  // Sequence branch: unidirectional LSTM with explicit zero initial states.
  int sequence_length = 50;  // L frames (13 in the task experiment, §6.8.2)
  int lstm_hidden = 64;
  int lstm_layers = 1;
  // "fused": the whole-sequence LSTM and dense head kernels of fused_lstm.cpp (one autograd
  // node per layer); "torch": torch::nn::LSTM and torch::nn::Linear forwards (the code before
  // the fused kernels). Same parameters, names and numbers (to float rounding): the switch
  // exists to compare the two (tests, bench_training), not to change results.
  std::string lstm_kernel = "fused";

  // Image branch: one backbone shared by the full frame and the hand crop.
  std::string backbone = "small";           // "small" | "vgg19" | "torchscript"
  std::string backbone_weights;             // TorchScript file (vgg19, torchscript)
  std::string backbone_training = "scratch";  // small: "scratch" | "frozen" (pre-trained, cached)
  int pretrain_epochs = 5;                  // small + frozen: epochs of end-to-end pre-training
  int image_size = 64;                      // backbone input side in px (vgg19: 224)
  std::array<double, 3> pixel_mean_rgb = {123.68, 116.779, 103.939};  // VGG means, R G B
  double pixel_scale = 1.0 / 64.0;          // applied after the mean (vgg19: 1, raw 0..255)
  std::string channel_order = "rgb";        // what the backbone is fed: "rgb" | "bgr"
  std::vector<std::int64_t> backbone_output;  // expected per-image output shape; [] = any
  std::vector<int> small_channels = {16, 32, 32};  // small CNN: conv3x3 + ReLU + 2x2 pool each

  // Head: these widths, then the output layer (classes): three FC layers by default.
  std::vector<int> dense = {256, 64};

  // Training (SGD, Nesterov momentum, Keras time decay lr / (1 + decay * step)).
  double learning_rate = 1e-2;
  double lr_decay = 1e-6;
  double momentum = 0.9;
  bool nesterov = true;
  int batch_size = 32;
  int epochs = 40;
  double idle_weight = 0.2;   // class weight of label 0
  double grasp_weight = 1.0;  // class weight of labels 1..K
  int feature_batch = 16;     // frames per backbone forward when computing features
};

// Thesis defaults for `kind` (learning rates 1e-4 hand, 1e-2 gaze, 1e-3 combined; VR as gaze).
NetworkConfig DefaultConfig(NetworkKind kind);
// backbone = "vgg19": 224 px, raw 0..255 minus the VGG means, BGR (Caffe/Keras weights),
// output (512, 7, 7) (pool5 of configuration E), frozen. Other backbones are left unchanged.
void ApplyBackbonePreset(NetworkConfig& config);
// Range and consistency checks; throws ConfigError naming the key.
void ValidateConfig(const NetworkConfig& config);

// The TOML table (keys = option names with '_', e.g. sequence_length) and its reader, which
// starts from DefaultConfig(network) and rejects unknown keys, naming `source`.
std::string ToToml(const NetworkConfig& config);
NetworkConfig ParseConfigToml(const std::string& text, const std::string& source);
NetworkConfig LoadConfigFile(const std::filesystem::path& path);

}  // namespace handpose::prediction
