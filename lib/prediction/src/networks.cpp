// Network modules, input tensors and model metadata.
#include <cmath>

#include <fmt/format.h>

#include "handpose/core/atomic_file.hpp"
#include "handpose/core/error.hpp"
#include "internal.hpp"

namespace handpose::prediction::internal {

SmallCnnImpl::SmallCnnImpl(const std::vector<int>& channels, int image_size) {
  body = register_module("body", torch::nn::Sequential());
  std::int64_t in = 3, side = image_size;
  for (int width : channels) {
    body->push_back(torch::nn::Conv2d(torch::nn::Conv2dOptions(in, width, 3).padding(1)));
    body->push_back(torch::nn::ReLU());
    body->push_back(torch::nn::MaxPool2d(torch::nn::MaxPool2dOptions(2)));
    in = width;
    side /= 2;
    if (side < 1)
      throw ConfigError(fmt::format("small_channels: {} pooling layers do not fit image_size {}",
                                    channels.size(), image_size));
  }
  out_dims = in * side * side;
}

torch::Tensor SmallCnnImpl::forward(const torch::Tensor& x) { return body->forward(x).flatten(1); }

GraspNetImpl::GraspNetImpl(const NetworkConfig& c, const NetDims& d) : config(c), dims(d) {
  std::int64_t head_in = 0;
  if (dims.scratch_backbone) {
    backbone = register_module("backbone", SmallCnn(c.small_channels, c.image_size));
    head_in += 2 * backbone->out_dims;
  } else {
    head_in += dims.image_features;
  }
  if (dims.sequence > 0) {
    if (c.lstm_kernel == "torch") {
      torch_lstm = register_module(
          "lstm", torch::nn::LSTM(torch::nn::LSTMOptions(dims.sequence, c.lstm_hidden)
                                      .num_layers(c.lstm_layers)
                                      .batch_first(true)));
      lstm = torch_lstm.ptr();
    } else {
      fused_lstm = register_module("lstm", FusedLstm(dims.sequence, c.lstm_hidden, c.lstm_layers));
      lstm = fused_lstm.ptr();
    }
    head_in += c.lstm_hidden;
  }
  head = register_module("head", torch::nn::Sequential());
  std::int64_t in = head_in;
  for (int width : c.dense) {
    head->push_back(torch::nn::Linear(in, width));
    head->push_back(torch::nn::ReLU());
    in = width;
  }
  head->push_back(torch::nn::Linear(in, dims.classes));
}

std::tuple<torch::Tensor, torch::Tensor> GraspNetImpl::ZeroState(std::int64_t batch) const {
  auto z = torch::zeros({config.lstm_layers, batch, config.lstm_hidden});
  return {z, z.clone()};
}

torch::Tensor GraspNetImpl::LstmOutputs(const torch::Tensor& seq) {
  const auto state = ZeroState(seq.size(0));
  if (fused_lstm) return std::get<0>(fused_lstm->forward(seq, state));
  return std::get<0>(torch_lstm->forward(seq, state));
}

torch::Tensor GraspNetImpl::ImageVector(const torch::Tensor& image_input) {
  if (!dims.scratch_backbone) return image_input;
  // Frame and crop of every row through the shared backbone as one 2B batch (fewer, larger
  // convolutions than two B batches); rows of B×2F are [frame features ‖ crop features].
  const auto batch = image_input.size(0);
  return backbone->forward(image_input.flatten(0, 1)).view({batch, -1});
}

torch::Tensor GraspNetImpl::SequenceVector(const torch::Tensor& seq, const torch::Tensor& lengths) {
  // The padded batch runs unpacked and each row's last-layer output at its own last valid step
  // is taken: the state after step len-1 depends on steps < len only, so this is the packed
  // h_n. Packing is avoided on purpose: libtorch's CPU packed LSTM narrows its precomputed input
  // gates once per step, and every NarrowBackward zero-fills a buffer of the whole packed
  // sequence, so backward costs O(T^2) memory traffic (70 % of an epoch at L = 50, measured).
  const auto batch = seq.size(0);
  const auto out = LstmOutputs(seq);  // B×T×H, batch_first
  const auto last = (lengths - 1).view({batch, 1, 1}).expand({batch, 1, out.size(2)});
  return out.gather(1, last).squeeze(1);
}

torch::Tensor GraspNetImpl::SequenceOutputs(const torch::Tensor& seq) {
  return LstmOutputs(seq);
}

torch::Tensor GraspNetImpl::Head(const torch::Tensor& image_vec, const torch::Tensor& seq_vec) {
  if (config.lstm_kernel == "fused") {
    // The same Linear parameters through the fused dense kernel: at the thesis sizes the first
    // layer of the combined head ((2 x 2048 + 64) x 256) costs more than the whole LSTM, and
    // libtorch's BLAS here runs it at a third of the AVX2 kernel's speed; the frozen features
    // also need no input gradient.
    torch::Tensor x;
    bool first = true;
    for (const auto& child : head->children()) {
      if (const auto* linear = child->as<torch::nn::Linear>()) {
        if (first) {
          x = image_vec.defined() ? FusedLinear(image_vec, seq_vec, linear->weight, linear->bias)  // seq_vec may be undefined (hand)
                                  : FusedLinear(seq_vec, {}, linear->weight, linear->bias);
          first = false;
        } else {
          x = FusedLinear(x, {}, linear->weight, linear->bias);
        }
      } else {
        x = torch::relu(x);  // the head holds Linear and ReLU only (constructor)
      }
    }
    return x;
  }
  std::vector<torch::Tensor> parts;
  if (image_vec.defined()) parts.push_back(image_vec);
  if (seq_vec.defined()) parts.push_back(seq_vec);
  return head->forward(parts.size() == 1 ? parts[0] : torch::cat(parts, 1));
}

torch::Tensor GraspNetImpl::forward(const torch::Tensor& image_input, const torch::Tensor& seq,
                                    const torch::Tensor& lengths) {
  torch::Tensor image_vec, seq_vec;
  if (UsesImages(config.kind)) image_vec = ImageVector(image_input);
  if (dims.sequence > 0) seq_vec = SequenceVector(seq, lengths);
  return Head(image_vec, seq_vec);
}

Batch MakeBatch(const Inputs& in, const NetworkConfig& config, const std::vector<std::int64_t>& rows) {
  Batch b;
  const auto n = static_cast<std::int64_t>(rows.size());
  auto row_index = torch::from_blob(const_cast<std::int64_t*>(rows.data()), {n}, torch::kInt64).clone();
  b.labels = in.labels.index_select(0, row_index);
  if (UsesImages(config.kind)) {
    if (in.features.defined()) {
      b.image_input = in.features.index_select(0, row_index);
    } else {
      const auto u8 = in.images.index_select(0, row_index);  // B×2×3×S×S
      const auto s = u8.sizes();
      b.image_input = PreprocessImages(u8.reshape({n * 2, 3, s[3], s[4]}), config)
                          .reshape({n, 2, 3, s[3], s[4]});
    }
  }
  if (UsesSequence(config.kind)) {
    std::int64_t t_max = 1;
    for (auto r : rows) {
      const auto& w = in.windows[static_cast<std::size_t>(r)];
      t_max = std::max(t_max, w.end - w.begin);
    }
    auto idx = torch::empty({n, t_max}, torch::kInt64);
    auto lengths = torch::empty({n}, torch::kInt64);
    auto* ip = idx.data_ptr<std::int64_t>();
    auto* lp = lengths.data_ptr<std::int64_t>();
    for (std::int64_t i = 0; i < n; ++i) {
      const auto& w = in.windows[static_cast<std::size_t>(rows[static_cast<std::size_t>(i)])];
      lp[i] = w.end - w.begin;
      for (std::int64_t t = 0; t < t_max; ++t) ip[i * t_max + t] = std::min(w.begin + t, w.end - 1);
    }
    b.seq = in.seq.index_select(0, idx.view({-1})).view({n, t_max, in.seq.size(1)});
    b.lengths = lengths;
  }
  return b;
}

std::vector<std::string> SequenceChannelNames(NetworkKind kind) {
  std::vector<std::string> names;
  if (kind == NetworkKind::kGaze || kind == NetworkKind::kCombined)
    return {"gaze_rel_x_px", "gaze_rel_y_px", "gaze_valid"};
  if (kind == NetworkKind::kVrHand || kind == NetworkKind::kVrCombined) {
    const char* points[] = {"wrist", "palm", "palm_normal_tip", "thumb_tip", "index_tip",
                            "middle_tip", "ring_tip", "pinky_tip"};
    for (const char* p : points)
      for (const char* axis : {"x", "y", "z"}) names.push_back(fmt::format("hand_{}_{}_mm", p, axis));
  }
  if (kind == NetworkKind::kVrGaze || kind == NetworkKind::kVrCombined)
    for (const char* axis : {"x", "y", "z"}) names.push_back(fmt::format("gaze_{}_mm", axis));
  return names;
}

torch::Tensor SequenceChannels(NetworkKind kind, const io::GraspSamples& s) {
  const auto n = s.size();
  const auto src = s.source.empty() ? std::string("<memory>") : s.source;
  if (kind == NetworkKind::kGaze || kind == NetworkKind::kCombined) {
    if (!s.has_gaze())
      throw InputError::At(src, "/frames/gaze_rel", "gaze relative to the object box for network " + NetworkName(kind), "none");
    auto out = torch::zeros({n, 3});
    auto a = out.accessor<float, 2>();
    for (std::int64_t i = 0; i < n; ++i) {
      if (!s.gaze_valid[static_cast<std::size_t>(i)]) continue;  // stays 0, 0, valid = 0
      a[i][0] = s.gaze_rel(i, 0);
      a[i][1] = s.gaze_rel(i, 1);
      a[i][2] = 1.0f;
    }
    return out;
  }
  if (kind == NetworkKind::kHand) return {};
  if (!s.has_vr())
    throw InputError::At(src, "/frames/vr_hand", "VR hand and gaze vectors for network " + NetworkName(kind), "none");
  const auto hand = torch::from_blob(const_cast<float*>(s.vr_hand.data()), {n, io::kVrHandDims}).clone();
  const auto gaze = torch::from_blob(const_cast<float*>(s.vr_gaze.data()), {n, 3}).clone();
  if (kind == NetworkKind::kVrHand) return hand;
  if (kind == NetworkKind::kVrGaze) return gaze;
  return torch::cat({hand, gaze}, 1);
}

InputNorm FitNorm(NetworkKind kind, const torch::Tensor& ch, const io::GraspSamples& s) {
  InputNorm norm;
  if (!ch.defined()) return norm;
  const bool gaze2d = kind == NetworkKind::kGaze || kind == NetworkKind::kCombined;
  torch::Tensor rows = ch.to(torch::kFloat64);
  if (gaze2d) {
    auto valid = ch.select(1, 2) > 0.5;
    if (valid.sum().item<std::int64_t>() < 2)
      throw InputError::At(s.source.empty() ? "<memory>" : s.source, "/frames/gaze_valid",
                           "at least 2 valid gaze samples in the training set", "fewer");
    rows = rows.index({valid});
  }
  const auto mean = rows.mean(0);
  const auto stddev = rows.std(0, /*unbiased=*/false);
  for (std::int64_t c = 0; c < ch.size(1); ++c) {
    double m = mean[c].item<double>(), sd = stddev[c].item<double>();
    if (gaze2d && c == 2) m = 0, sd = 1;  // the validity flag stays 0/1
    if (!(sd > 1e-12)) sd = 1;            // a constant channel is only centred
    norm.mean.push_back(static_cast<float>(m));
    norm.stddev.push_back(static_cast<float>(sd));
  }
  return norm;
}

torch::Tensor ApplyNorm(NetworkKind kind, const torch::Tensor& ch, const InputNorm& norm) {
  if (!ch.defined()) return ch;
  if (static_cast<std::int64_t>(norm.mean.size()) != ch.size(1))
    throw Error(fmt::format("model expects {} input channels, data has {}", norm.mean.size(), ch.size(1)));
  const auto mean = torch::tensor(norm.mean), sd = torch::tensor(norm.stddev);
  auto out = (ch - mean) / sd;
  if (kind == NetworkKind::kGaze || kind == NetworkKind::kCombined)
    out = out * ch.select(1, 2).unsqueeze(1);  // invalid gaze rows: all channels 0
  return out.contiguous();
}

torch::Tensor ResizedImages(const io::GraspSamples& s, int size) {
  const auto n = s.size();
  auto out = torch::empty({n, 2, 3, size, size}, torch::kUInt8);
  const std::pair<const std::vector<std::uint8_t>*, std::pair<int, int>> sources[2] = {
      {&s.image, {s.image_height, s.image_width}}, {&s.hand_crop, {s.crop_height, s.crop_width}}};
  constexpr std::int64_t kChunk = 256;
  for (int k = 0; k < 2; ++k) {
    const auto& [bytes, hw] = sources[k];
    const auto [h, w] = hw;
    for (std::int64_t b = 0; b < n; b += kChunk) {
      const auto m = std::min(kChunk, n - b);
      auto chunk = torch::from_blob(const_cast<std::uint8_t*>(bytes->data()) + b * h * w * 3,
                                    {m, h, w, 3}, torch::kUInt8)
                       .permute({0, 3, 1, 2});
      torch::Tensor resized;
      if (h == size && w == size) {
        resized = chunk;
      } else {
        resized = torch::nn::functional::interpolate(
                      chunk.to(torch::kFloat32),
                      torch::nn::functional::InterpolateFuncOptions()
                          .size(std::vector<std::int64_t>{size, size})
                          .mode(torch::kBilinear)
                          .align_corners(false))
                      .round()
                      .clamp(0, 255)
                      .to(torch::kUInt8);
      }
      out.slice(0, b, b + m).select(1, k).copy_(resized);
    }
  }
  return out;
}

torch::Tensor PreprocessImages(const torch::Tensor& u8, const NetworkConfig& c) {
  const auto mean = torch::tensor({static_cast<float>(c.pixel_mean_rgb[0]),
                                   static_cast<float>(c.pixel_mean_rgb[1]),
                                   static_cast<float>(c.pixel_mean_rgb[2])})
                        .view({1, 3, 1, 1});
  auto x = (u8.to(torch::kFloat32) - mean) * static_cast<float>(c.pixel_scale);
  if (c.channel_order == "bgr") x = x.flip({1});
  return x.contiguous();
}

std::string PreprocessingKey(const NetworkConfig& c) {
  return fmt::format("size={} mean_rgb={:.9g},{:.9g},{:.9g} scale={:.9g} order={} resize=bilinear",
                     c.image_size, c.pixel_mean_rgb[0], c.pixel_mean_rgb[1], c.pixel_mean_rgb[2],
                     c.pixel_scale, c.channel_order);
}

Inputs BuildInputs(const NetworkConfig& config, const io::GraspSamples& s, const InputNorm& norm,
                   const Backbone* backbone, const std::filesystem::path& cache,
                   FeatureCacheStats* stats) {
  Inputs in;
  in.labels = torch::tensor(std::vector<std::int64_t>(s.label.begin(), s.label.end()), torch::kInt64);
  if (UsesSequence(config.kind)) {
    in.seq = ApplyNorm(config.kind, SequenceChannels(config.kind, s), norm);
    in.windows = io::Windows(s, config.sequence_length);
  }
  if (UsesImages(config.kind)) {
    const auto src = s.source.empty() ? std::string("<memory>") : s.source;
    if (!s.has_images() || !s.has_crops())
      throw InputError::At(src, "/frames/image, /frames/hand_crop",
                           "full frames and hand crops for network " + NetworkName(config.kind),
                           s.has_images() ? "no hand crops" : "no images");
    if (backbone != nullptr) {
      in.features = FrozenFeatures(*backbone, config, s, cache, stats);
      if (!torch::isfinite(in.features).all().item<bool>())
        throw InputError::At(src, "backbone features", "finite values", "NaN or infinity");
    } else {
      in.images = ResizedImages(s, config.image_size);
    }
  }
  return in;
}

torch::Tensor ForwardAll(GraspNet& net, const Inputs& in, const NetworkConfig& config, int batch) {
  torch::NoGradGuard no_grad;
  net->eval();
  const auto n = in.labels.size(0);
  std::vector<torch::Tensor> parts;
  for (std::int64_t b = 0; b < n; b += batch) {
    std::vector<std::int64_t> rows;
    for (std::int64_t r = b; r < std::min(n, b + batch); ++r) rows.push_back(r);
    const auto bt = MakeBatch(in, config, rows);
    parts.push_back(net->forward(bt.image_input, bt.seq, bt.lengths));
  }
  net->train();
  if (parts.empty()) return torch::empty({0, net->dims.classes});
  return torch::cat(parts, 0);
}

nlohmann::json MetaToJson(const ModelMeta& m) {
  nlohmann::json j;
  j["format"] = kModelFormat;
  j["format_version"] = kModelVersion;
  j["network"] = NetworkName(m.config.kind);
  j["config_toml"] = ToToml(m.config);
  j["class_names"] = m.class_names;
  j["dims"] = {{"classes", m.dims.classes},
               {"sequence", m.dims.sequence},
               {"image_features", m.dims.image_features},
               {"scratch_backbone", m.dims.scratch_backbone}};
  j["preprocessing"] = {{"sequence_channels", SequenceChannelNames(m.config.kind)},
                        {"sequence_mean", m.norm.mean},
                        {"sequence_std", m.norm.stddev},
                        {"sequence_length", m.config.sequence_length},
                        {"window", "last L rows of the trial, shorter at the trial start"},
                        {"image", PreprocessingKey(m.config)},
                        {"backbone", m.backbone_id},
                        {"backbone_weights_sha256", m.backbone_weights_sha256},
                        {"feature_key", m.feature_key}};
  j["libtorch"] = TORCH_VERSION;
  for (const auto& [k, v] : m.extra.items()) j[k] = v;
  return j;
}

ModelMeta MetaFromJson(const nlohmann::json& j, const std::string& source) {
  try {
    if (j.at("format") != kModelFormat || j.at("format_version").get<int>() > kModelVersion)
      throw InputError::At(source, "format", fmt::format("{} version <= {}", kModelFormat, kModelVersion),
                           j.at("format").dump() + " " + j.at("format_version").dump());
    ModelMeta m;
    m.config = ParseConfigToml(j.at("config_toml").get<std::string>(), source + ": config_toml");
    m.class_names = j.at("class_names").get<std::vector<std::string>>();
    const auto& d = j.at("dims");
    m.dims = {d.at("classes").get<std::int64_t>(), d.at("sequence").get<std::int64_t>(),
              d.at("image_features").get<std::int64_t>(), d.at("scratch_backbone").get<bool>()};
    const auto& p = j.at("preprocessing");
    m.norm.mean = p.at("sequence_mean").get<std::vector<float>>();
    m.norm.stddev = p.at("sequence_std").get<std::vector<float>>();
    m.backbone_id = p.at("backbone").get<std::string>();
    m.backbone_weights_sha256 = p.at("backbone_weights_sha256").get<std::string>();
    m.feature_key = p.at("feature_key").get<std::string>();
    for (const char* key : {"best_epoch", "epochs_done", "provenance"})
      if (j.contains(key)) m.extra[key] = j[key];
    return m;
  } catch (const nlohmann::json::exception& e) {
    throw InputError::At(source, "", "a handpose.grasp_model JSON document", e.what());
  }
}

void SaveAtomic(const std::filesystem::path& path, const std::function<void(const std::string&)>& save) {
  AtomicOutput out(path);
  try {
    save(out.temp_path().string());
  } catch (const c10::Error& e) {
    throw IoError(fmt::format("{}: cannot write: {}", path.string(), e.what_without_backtrace()));
  }
  out.Commit();
}

}  // namespace handpose::prediction::internal
