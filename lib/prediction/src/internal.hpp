// libtorch internals of the prediction module: the network modules, input tensors, the
// backbones and the model-folder metadata. Only src/*.cpp include this (torch headers are slow).
#pragma once

#include <torch/script.h>
#include <torch/torch.h>

#include <nlohmann/json.hpp>

#include "fused_lstm.hpp"
#include "handpose/prediction/train.hpp"
#include "handpose/io/formats.hpp"

namespace handpose::prediction::internal {

inline constexpr const char* kModelFormat = io::kGraspModelFormat;
inline constexpr int kModelVersion = io::kGraspModelVersion;
using io::kFeatureCacheFormat;

// Sizes the network is built from (saved in model.json so a folder rebuilds the same net).
struct NetDims {
  std::int64_t classes = 0;
  std::int64_t sequence = 0;        // per-frame channels of the LSTM input, 0 = no LSTM
  std::int64_t image_features = 0;  // per-frame frozen features (both images), 0 = none
  bool scratch_backbone = false;    // the small CNN is part of the network
};

struct SmallCnnImpl : torch::nn::Module {
  SmallCnnImpl(const std::vector<int>& channels, int image_size);
  torch::Tensor forward(const torch::Tensor& x);  // B×3×S×S float -> B×F
  torch::nn::Sequential body{nullptr};
  std::int64_t out_dims = 0;
};
TORCH_MODULE(SmallCnn);

struct GraspNetImpl : torch::nn::Module {
  GraspNetImpl(const NetworkConfig& config, const NetDims& dims);
  // image_input: B×2×3×S×S float (scratch backbone) or B×F features; seq: B×T×D right-padded,
  // lengths: int64 B (valid steps). Returns logits B×C.
  torch::Tensor forward(const torch::Tensor& image_input, const torch::Tensor& seq,
                        const torch::Tensor& lengths);
  torch::Tensor ImageVector(const torch::Tensor& image_input);
  torch::Tensor SequenceVector(const torch::Tensor& seq, const torch::Tensor& lengths);
  // Last-layer hidden state after every step of whole sequences from the zero state: the
  // streaming LSTM evaluated offline (B×T×H).
  torch::Tensor SequenceOutputs(const torch::Tensor& seq);
  torch::Tensor Head(const torch::Tensor& image_vec, const torch::Tensor& seq_vec);
  std::tuple<torch::Tensor, torch::Tensor> ZeroState(std::int64_t batch) const;
  // B x T x H outputs of the LSTM (fused or torch::nn::LSTM, config.lstm_kernel) from zero states.
  torch::Tensor LstmOutputs(const torch::Tensor& seq);

  NetworkConfig config;
  NetDims dims;
  SmallCnn backbone{nullptr};
  // Registered as "lstm" (parameters lstm.weight_ih_l0, ...) whichever kernel runs; lstm is
  // the one of fused_lstm / torch_lstm that is set.
  std::shared_ptr<torch::nn::Module> lstm;
  FusedLstm fused_lstm{nullptr};
  torch::nn::LSTM torch_lstm{nullptr};
  torch::nn::Sequential head{nullptr};
};
TORCH_MODULE(GraspNet);

// A frozen feature extractor: TorchScript file or a pre-trained SmallCnn.
struct Backbone {
  std::function<torch::Tensor(const torch::Tensor&)> forward;  // B×3×S×S -> B×F
  std::string id;              // "torchscript:<file name>" or "small-pretrained"
  std::string weights_sha256;  // of the file, or of the serialised parameters
  std::int64_t dims = 0;       // F per image
};
Backbone LoadTorchScriptBackbone(const NetworkConfig& config);
Backbone SmallBackbone(SmallCnn cnn, const NetworkConfig& config);
std::string SmallCnnSha256(SmallCnn& cnn);

// Everything a batch is cut from. Sequence rows are standardised; images stay uint8.
struct Inputs {
  torch::Tensor seq;       // N×D float
  std::vector<io::WindowRange> windows;
  torch::Tensor images;    // N×2×3×S×S uint8, resized (scratch backbone)
  torch::Tensor features;  // N×F float (frozen backbone)
  torch::Tensor labels;    // N int64
};
struct Batch {
  torch::Tensor image_input, seq, lengths, labels;
};
Batch MakeBatch(const Inputs& in, const NetworkConfig& config, const std::vector<std::int64_t>& rows);

// Raw per-frame sequence channels (gaze: x_px, y_px, valid; VR: hand 24 + gaze 3).
torch::Tensor SequenceChannels(NetworkKind kind, const io::GraspSamples& samples);
std::vector<std::string> SequenceChannelNames(NetworkKind kind);
// Frame and crop resized to S×S: N×2×3×S×S uint8.
torch::Tensor ResizedImages(const io::GraspSamples& samples, int size);
// uint8 B×3×S×S (RGB) -> float, mean-subtracted, scaled, in the backbone's channel order.
torch::Tensor PreprocessImages(const torch::Tensor& images_u8, const NetworkConfig& config);
std::string PreprocessingKey(const NetworkConfig& config);

// Features N×2F of every frame, through the cache (see WarmFeatureCache).
torch::Tensor FrozenFeatures(const Backbone& backbone, const NetworkConfig& config,
                             const io::GraspSamples& samples, const std::filesystem::path& cache,
                             FeatureCacheStats* stats);

// Standardisation fitted on the training rows (valid gaze only); applied to every split.
struct InputNorm {
  std::vector<float> mean, stddev;
};
InputNorm FitNorm(NetworkKind kind, const torch::Tensor& channels, const io::GraspSamples& samples);
torch::Tensor ApplyNorm(NetworkKind kind, const torch::Tensor& channels, const InputNorm& norm);

// Builds the inputs of `samples` for `config` (backbone may be null for non-image networks
// or scratch training).
Inputs BuildInputs(const NetworkConfig& config, const io::GraspSamples& samples,
                   const InputNorm& norm, const Backbone* backbone,
                   const std::filesystem::path& cache, FeatureCacheStats* stats);

// Forward over all rows in batches, eval mode, no grad: logits N×C.
torch::Tensor ForwardAll(GraspNet& net, const Inputs& in, const NetworkConfig& config, int batch);

struct ModelMeta {
  NetworkConfig config;
  std::vector<std::string> class_names;
  NetDims dims;
  InputNorm norm;
  std::string backbone_id, backbone_weights_sha256, feature_key;
  nlohmann::json extra = nlohmann::json::object();  // best_epoch, provenance, ...
};
nlohmann::json MetaToJson(const ModelMeta& meta);
ModelMeta MetaFromJson(const nlohmann::json& j, const std::string& source);

// Runs `save(temp_path)` and renames the temporary over `path` (a crash keeps the old file).
void SaveAtomic(const std::filesystem::path& path, const std::function<void(const std::string&)>& save);

}  // namespace handpose::prediction::internal

namespace handpose::prediction {
struct TrainedModel::Impl {
  std::filesystem::path dir;
  internal::ModelMeta meta;
  mutable internal::GraspNet net{nullptr};
  std::optional<internal::Backbone> backbone;  // frozen backbones only
};
}  // namespace handpose::prediction
