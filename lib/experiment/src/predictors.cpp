#include "handpose/experiment/predictors.hpp"

#include <algorithm>
#include <cmath>

#include <fmt/format.h>

#include "handpose/core/error.hpp"
#include "handpose/eval/centroid_baseline.hpp"
#ifdef HANDPOSE_EXPERIMENT_WITH_PREDICTION
#include "handpose/prediction/config.hpp"
#include "handpose/prediction/train.hpp"
#endif

namespace handpose::experiment {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

const std::vector<std::string> kTorchNetworks = {"hand", "gaze", "combined", "vr-hand", "vr-gaze", "vr-combined"};

Eigen::MatrixXf PredictCentroid(const PredictorSettings& s, const PredictorRun& run, json* info) {
  const eval::CentroidModel m = eval::FitCentroid(*run.train, s.centroid_window);
  (*info)["window"] = s.centroid_window;
  return eval::PredictCentroid(m, *run.test);
}

#ifdef HANDPOSE_EXPERIMENT_WITH_PREDICTION
prediction::NetworkConfig NetworkConfigFor(const PredictorSettings& s, const std::string& network) {
  const prediction::NetworkKind kind = prediction::ParseNetworkKind(network);
  prediction::NetworkConfig config = prediction::DefaultConfig(kind);
  if (!s.train_configs.empty()) {
    // A configured folder is used or refused, never silently replaced by the built-in configs.
    const fs::path file = s.train_configs / (network + s.config_suffix + ".toml");
    if (!fs::is_directory(s.train_configs))
      throw ConfigError(fmt::format("--train-configs {}: no such folder", s.train_configs.string()));
    if (!fs::is_regular_file(file))
      throw ConfigError(fmt::format("--train-configs {}: no training config {} for network '{}'", s.train_configs.string(),
                                    file.filename().string(), network));
    config = prediction::LoadConfigFile(file);
    if (config.kind != kind)
      throw ConfigError(fmt::format("{}: network '{}', expected '{}'", file.string(), prediction::NetworkName(config.kind), network));
  }
  if (s.epochs > 0) config.epochs = s.epochs;
  if (s.sequence_length > 0) {
    config.sequence_length = s.sequence_length;
  } else if (s.frame_stride > 1) {
    // L is in frames: keep the window's duration at fps / stride.
    config.sequence_length = std::max(2, static_cast<int>(std::lround(static_cast<double>(config.sequence_length) / s.frame_stride)));
  }
  prediction::ValidateConfig(config);
  return config;
}

Eigen::MatrixXf PredictNetwork(const std::string& network, const PredictorSettings& s, const PredictorRun& run, json* info) {
  prediction::TrainOptions opts;
  opts.config = NetworkConfigFor(s, network);
  opts.seed = s.seed;
  opts.threads = s.threads;
  opts.out_dir = run.model_dir;
  opts.resume = fs::exists(opts.out_dir / "train_state.json");  // an interrupted fold continues
  opts.provenance = run.provenance;
  opts.show_progress = s.show_progress;
  opts.interrupt_after_batches = s.interrupt_after_batches;
  const prediction::TrainResult tr = prediction::TrainNetwork(opts, *run.train, nullptr);
  (*info)["epochs"] = opts.config.epochs;
  (*info)["best_epoch"] = tr.best_epoch;
  (*info)["resumed"] = tr.resumed;
  (*info)["config_toml"] = prediction::ToToml(opts.config);
  if (!tr.history.empty()) {
    (*info)["final_train_loss"] = tr.history.back().train_loss;
    (*info)["final_train_accuracy"] = tr.history.back().train_accuracy;
    // Over every epoch, also those of an interrupted attempt (the history survives a resume).
    double train_s = 0;
    for (const auto& m : tr.history)
      for (const double v : {m.seconds, m.validation_seconds, m.checkpoint_seconds})
        if (std::isfinite(v)) train_s += v;
    (*info)["train_seconds"] = train_s;
  }
  const prediction::TrainedModel model = prediction::LoadTrainedModel(opts.out_dir, s.checkpoint);
  prediction::PredictOptions predict;
  predict.threads = s.threads;
  return prediction::Predict(model, *run.test, predict);
}
#endif

std::vector<Predictor> MakePredictors() {
  std::vector<Predictor> p;
  p.push_back({"centroid", false, PredictCentroid});
#ifdef HANDPOSE_EXPERIMENT_WITH_PREDICTION
  for (const auto& name : kTorchNetworks)
    p.push_back({name, name == "hand" || name == "combined",
                 [name](const PredictorSettings& s, const PredictorRun& run, json* info) { return PredictNetwork(name, s, run, info); }});
#endif
  return p;
}

}  // namespace

const std::vector<Predictor>& Predictors() {
  static const std::vector<Predictor> predictors = MakePredictors();
  return predictors;
}

std::vector<std::string> KnownPredictorNames() {
  std::vector<std::string> names = kTorchNetworks;
  names.push_back("centroid");
  return names;
}

const Predictor& FindPredictor(const std::string& name) {
  for (const auto& p : Predictors())
    if (p.name == name) return p;
  if (std::find(kTorchNetworks.begin(), kTorchNetworks.end(), name) != kTorchNetworks.end())
    throw UsageError(fmt::format("network '{}' needs libtorch, and this build has HANDPOSE_WITH_TORCH=OFF (use --networks centroid)", name));
  throw UsageError(fmt::format("unknown network '{}' (expected hand, gaze, combined, vr-hand, vr-gaze, vr-combined or centroid)", name));
}

}  // namespace handpose::experiment
