#include "handpose/core/config_keys.hpp"
#include "handpose/prediction/config.hpp"

#include <cmath>
#include <sstream>

#include <fmt/format.h>
#include <fmt/ranges.h>
#include <toml++/toml.h>

#include "handpose/core/atomic_file.hpp"
#include "handpose/core/error.hpp"

namespace handpose::prediction {

namespace {
constexpr std::array<std::pair<NetworkKind, const char*>, 6> kNames = {{
    {NetworkKind::kHand, "hand"},
    {NetworkKind::kGaze, "gaze"},
    {NetworkKind::kCombined, "combined"},
    {NetworkKind::kVrHand, "vr-hand"},
    {NetworkKind::kVrGaze, "vr-gaze"},
    {NetworkKind::kVrCombined, "vr-combined"},
}};
}  // namespace

NetworkKind ParseNetworkKind(const std::string& name) {
  for (const auto& [kind, text] : kNames)
    if (name == text) return kind;
  throw ConfigError(fmt::format(
      "network: expected one of hand, gaze, combined, vr-hand, vr-gaze, vr-combined, got '{}'",
      name));
}

std::string NetworkName(NetworkKind kind) {
  for (const auto& [k, text] : kNames)
    if (k == kind) return text;
  return "?";
}

bool UsesImages(NetworkKind kind) {
  return kind == NetworkKind::kHand || kind == NetworkKind::kCombined;
}
bool UsesSequence(NetworkKind kind) { return kind != NetworkKind::kHand; }

NetworkConfig DefaultConfig(NetworkKind kind) {
  NetworkConfig c;
  c.kind = kind;
  switch (kind) {
    case NetworkKind::kHand: c.learning_rate = 1e-4; break;
    case NetworkKind::kCombined: c.learning_rate = 1e-3; break;
    default: c.learning_rate = 1e-2; break;
  }
  return c;
}

void ApplyBackbonePreset(NetworkConfig& c) {
  if (c.backbone != "vgg19") return;
  c.image_size = 224;
  c.pixel_scale = 1.0;
  c.channel_order = "bgr";
  c.backbone_output = {512, 7, 7};
  c.backbone_training = "frozen";
}

void ValidateConfig(const NetworkConfig& c) {
  auto need = [](bool ok, const char* key, const std::string& expected, const std::string& got) {
    if (!ok) throw ConfigError(fmt::format("{}: expected {}, got {}", key, expected, got));
  };
  need(c.sequence_length >= 1, "sequence_length", ">= 1", std::to_string(c.sequence_length));
  need(c.lstm_hidden >= 1, "lstm_hidden", ">= 1", std::to_string(c.lstm_hidden));
  need(c.lstm_layers >= 1, "lstm_layers", ">= 1", std::to_string(c.lstm_layers));
  need(c.lstm_kernel == "fused" || c.lstm_kernel == "torch", "lstm_kernel", "fused or torch",
       "'" + c.lstm_kernel + "'");
  need(c.backbone == "small" || c.backbone == "vgg19" || c.backbone == "torchscript", "backbone",
       "small, vgg19 or torchscript", "'" + c.backbone + "'");
  need(c.backbone_training == "scratch" || c.backbone_training == "frozen", "backbone_training",
       "scratch or frozen", "'" + c.backbone_training + "'");
  need(c.backbone == "small" || !c.backbone_weights.empty(), "backbone_weights",
       "a TorchScript file for backbone " + c.backbone, "nothing");
  need(c.channel_order == "rgb" || c.channel_order == "bgr", "channel_order", "rgb or bgr",
       "'" + c.channel_order + "'");
  need(c.image_size >= 4, "image_size", ">= 4", std::to_string(c.image_size));
  need(c.pixel_scale > 0 && std::isfinite(c.pixel_scale), "pixel_scale", "> 0",
       fmt::format("{}", c.pixel_scale));
  need(c.pretrain_epochs >= 1, "pretrain_epochs", ">= 1", std::to_string(c.pretrain_epochs));
  need(!c.small_channels.empty(), "small_channels", "at least one layer", "[]");
  for (int w : c.small_channels) need(w >= 1, "small_channels", "widths >= 1", std::to_string(w));
  for (int w : c.dense) need(w >= 1, "dense", "widths >= 1", std::to_string(w));
  for (auto d : c.backbone_output) need(d >= 1, "backbone_output", "extents >= 1", std::to_string(d));
  need(c.learning_rate > 0 && std::isfinite(c.learning_rate), "learning_rate", "> 0",
       fmt::format("{}", c.learning_rate));
  need(c.lr_decay >= 0, "lr_decay", ">= 0", fmt::format("{}", c.lr_decay));
  need(c.momentum >= 0 && c.momentum < 1, "momentum", "in [0, 1)", fmt::format("{}", c.momentum));
  need(!c.nesterov || c.momentum > 0, "nesterov", "momentum > 0 with Nesterov", "momentum 0");
  need(c.batch_size >= 1, "batch_size", ">= 1", std::to_string(c.batch_size));
  need(c.epochs >= 1, "epochs", ">= 1", std::to_string(c.epochs));
  need(c.idle_weight > 0 && c.grasp_weight > 0, "idle_weight/grasp_weight", "> 0",
       fmt::format("{}/{}", c.idle_weight, c.grasp_weight));
  need(c.feature_batch >= 1, "feature_batch", ">= 1", std::to_string(c.feature_batch));
}

std::string ToToml(const NetworkConfig& c) {
  // %.17g keeps every double exact through the round trip.
  auto num = [](double v) { return fmt::format("{:.17g}", v); };
  std::string out;
  out += fmt::format("network = \"{}\"\n", NetworkName(c.kind));
  out += fmt::format("sequence_length = {}\nlstm_hidden = {}\nlstm_layers = {}\n",
                     c.sequence_length, c.lstm_hidden, c.lstm_layers);
  out += fmt::format("lstm_kernel = \"{}\"\n", c.lstm_kernel);
  out += fmt::format("backbone = \"{}\"\nbackbone_weights = \"{}\"\nbackbone_training = \"{}\"\n",
                     c.backbone, c.backbone_weights, c.backbone_training);
  out += fmt::format("pretrain_epochs = {}\nimage_size = {}\n", c.pretrain_epochs, c.image_size);
  out += fmt::format("pixel_mean_rgb = [{}, {}, {}]\npixel_scale = {}\nchannel_order = \"{}\"\n",
                     num(c.pixel_mean_rgb[0]), num(c.pixel_mean_rgb[1]), num(c.pixel_mean_rgb[2]),
                     num(c.pixel_scale), c.channel_order);
  out += fmt::format("backbone_output = [{}]\nsmall_channels = [{}]\ndense = [{}]\n",
                     fmt::join(c.backbone_output, ", "), fmt::join(c.small_channels, ", "),
                     fmt::join(c.dense, ", "));
  out += fmt::format("learning_rate = {}\nlr_decay = {}\nmomentum = {}\nnesterov = {}\n",
                     num(c.learning_rate), num(c.lr_decay), num(c.momentum),
                     c.nesterov ? "true" : "false");
  out += fmt::format("batch_size = {}\nepochs = {}\nidle_weight = {}\ngrasp_weight = {}\n",
                     c.batch_size, c.epochs, num(c.idle_weight), num(c.grasp_weight));
  out += fmt::format("feature_batch = {}\n", c.feature_batch);
  return out;
}

namespace {

std::string KeyOf(const std::string_view key) {
  std::string k(key);
  for (char& ch : k)
    if (ch == '-') ch = '_';
  return k;
}

template <typename T>
T Get(const toml::node& node, const std::string& key, const std::string& source) {
  if constexpr (std::is_same_v<T, double>) {
    if (auto v = node.value<double>()) return *v;  // integers convert too
  } else if constexpr (std::is_same_v<T, bool>) {
    if (auto v = node.as_boolean()) return v->get();
  } else if constexpr (std::is_same_v<T, std::string>) {
    if (auto v = node.as_string()) return v->get();
  } else {
    if (auto v = node.as_integer()) return static_cast<T>(v->get());
  }
  throw ConfigError(fmt::format("{}: key '{}' has the wrong type", source, key));
}

template <typename T>
std::vector<T> GetList(const toml::node& node, const std::string& key, const std::string& source) {
  const auto* array = node.as_array();
  if (array == nullptr) throw ConfigError(fmt::format("{}: key '{}' must be a list", source, key));
  std::vector<T> out;
  for (const auto& item : *array) out.push_back(Get<T>(item, key, source));
  return out;
}

}  // namespace

NetworkConfig ParseConfigToml(const std::string& text, const std::string& source) {
  toml::table table;
  try {
    table = toml::parse(text, source);
  } catch (const toml::parse_error& e) {
    throw ConfigError(fmt::format("{}:{}:{}: {}", source, e.source().begin.line,
                                  e.source().begin.column, e.description()));
  }
  const auto* network = table.get("network");
  if (network == nullptr) throw ConfigError(fmt::format("{}: missing key 'network'", source));
  NetworkConfig c = DefaultConfig(ParseNetworkKind(Get<std::string>(*network, "network", source)));
  for (const auto& [raw_key, node] : table) {
    const std::string key = KeyOf(raw_key.str());
    if (key == "network") continue;
    if (key == "sequence_length") c.sequence_length = Get<int>(node, key, source);
    else if (key == "lstm_hidden") c.lstm_hidden = Get<int>(node, key, source);
    else if (key == "lstm_layers") c.lstm_layers = Get<int>(node, key, source);
    else if (key == "lstm_kernel") c.lstm_kernel = Get<std::string>(node, key, source);
    else if (key == "backbone") c.backbone = Get<std::string>(node, key, source);
    else if (key == "backbone_weights") c.backbone_weights = Get<std::string>(node, key, source);
    else if (key == "backbone_training") c.backbone_training = Get<std::string>(node, key, source);
    else if (key == "pretrain_epochs") c.pretrain_epochs = Get<int>(node, key, source);
    else if (key == "image_size") c.image_size = Get<int>(node, key, source);
    else if (key == "pixel_mean_rgb") {
      const auto v = GetList<double>(node, key, source);
      if (v.size() != 3) throw ConfigError(fmt::format("{}: pixel_mean_rgb needs 3 values", source));
      c.pixel_mean_rgb = {v[0], v[1], v[2]};
    } else if (key == "pixel_scale") c.pixel_scale = Get<double>(node, key, source);
    else if (key == "channel_order") c.channel_order = Get<std::string>(node, key, source);
    else if (key == "backbone_output") c.backbone_output = GetList<std::int64_t>(node, key, source);
    else if (key == "small_channels") c.small_channels = GetList<int>(node, key, source);
    else if (key == "dense") c.dense = GetList<int>(node, key, source);
    else if (key == "learning_rate") c.learning_rate = Get<double>(node, key, source);
    else if (key == "lr_decay") c.lr_decay = Get<double>(node, key, source);
    else if (key == "momentum") c.momentum = Get<double>(node, key, source);
    else if (key == "nesterov") c.nesterov = Get<bool>(node, key, source);
    else if (key == "batch_size") c.batch_size = Get<int>(node, key, source);
    else if (key == "epochs") c.epochs = Get<int>(node, key, source);
    else if (key == "idle_weight") c.idle_weight = Get<double>(node, key, source);
    else if (key == "grasp_weight") c.grasp_weight = Get<double>(node, key, source);
    else if (key == "feature_batch") c.feature_batch = Get<int>(node, key, source);
    else ThrowUnknownKey(source, key, {"network", "sequence_length", "lstm_hidden", "lstm_layers", "lstm_kernel", "backbone", "backbone_weights", "backbone_training", "pretrain_epochs", "image_size", "pixel_scale", "channel_order", "backbone_output", "small_channels", "dense", "learning_rate", "lr_decay", "momentum", "nesterov", "batch_size", "epochs", "idle_weight", "grasp_weight", "feature_batch"}, static_cast<std::int64_t>(node.source().begin.line));
  }
  ValidateConfig(c);
  return c;
}

NetworkConfig LoadConfigFile(const std::filesystem::path& path) {
  return ParseConfigToml(ReadFile(path), path.string());
}

}  // namespace handpose::prediction
