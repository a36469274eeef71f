// Copies a loaded GraspNet's LSTM and head parameters out of libtorch for the exporters.
#include "handpose/prediction/weights.hpp"

#include <fmt/format.h>

#include "handpose/core/error.hpp"
#include "internal.hpp"

namespace handpose::prediction {

namespace {

std::vector<float> Copy(const torch::Tensor& t) {
  const auto c = t.detach().to(torch::kFloat32).contiguous();
  return {c.data_ptr<float>(), c.data_ptr<float>() + c.numel()};
}

}  // namespace

SequenceNetworkWeights ExtractSequenceWeights(const TrainedModel& model) {
  const auto& impl = model.impl();
  const auto& meta = impl.meta;
  if (UsesImages(meta.config.kind) || !UsesSequence(meta.config.kind) || !impl.net->lstm)
    throw UsageError(fmt::format("{}: network {} has an image branch; only gaze and vr-* networks export here",
                                 impl.dir.string(), NetworkName(meta.config.kind)));
  SequenceNetworkWeights w;
  w.kind = meta.config.kind;
  w.sequence_length = meta.config.sequence_length;
  w.class_names = meta.class_names;
  w.channel_names = internal::SequenceChannelNames(w.kind);
  w.mean = meta.norm.mean;
  w.stddev = meta.norm.stddev;
  if (w.kind == NetworkKind::kGaze) w.valid_channel = 2;
  const auto params = impl.net->lstm->named_parameters();
  for (int l = 0; l < meta.config.lstm_layers; ++l) {
    LstmLayerWeights layer;
    const auto w_ih = params[fmt::format("weight_ih_l{}", l)];
    layer.input = static_cast<int>(w_ih.size(1));
    layer.hidden = meta.config.lstm_hidden;
    layer.w_ih = Copy(w_ih);
    layer.w_hh = Copy(params[fmt::format("weight_hh_l{}", l)]);
    layer.b_ih = Copy(params[fmt::format("bias_ih_l{}", l)]);
    layer.b_hh = Copy(params[fmt::format("bias_hh_l{}", l)]);
    w.lstm.push_back(std::move(layer));
  }
  for (const auto& child : impl.net->head->children()) {
    const auto* linear = child->as<torch::nn::Linear>();
    if (linear == nullptr) continue;  // ReLU
    DenseLayerWeights d;
    d.input = static_cast<int>(linear->weight.size(1));
    d.output = static_cast<int>(linear->weight.size(0));
    d.weight = Copy(linear->weight);
    d.bias = Copy(linear->bias);
    w.head.push_back(std::move(d));
  }
  if (w.channel_names.size() != w.mean.size() || w.lstm.empty() || w.lstm[0].input != static_cast<int>(w.mean.size()))
    throw InputError::At((impl.dir / "model.json").string(), "preprocessing",
                         fmt::format("{} channel means and stds for the LSTM input", w.channel_names.size()),
                         std::to_string(w.mean.size()));
  return w;
}

}  // namespace handpose::prediction
