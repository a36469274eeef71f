// Grasp predictors by name: the nearest-centroid baseline ("centroid") always, the libtorch
// networks (hand, gaze, combined, vr-hand, vr-gaze, vr-combined) when the build has
// prediction. A predictor trains on one fold's training samples and returns the test
// samples' N x C likelihoods.
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include "handpose/core/provenance.hpp"
#include "handpose/io/grasp_samples.hpp"

namespace handpose::experiment {

struct PredictorSettings {
  std::filesystem::path train_configs;  // folder of <network><suffix>.toml; empty: built-in configs
  std::string config_suffix;
  int epochs = 0, sequence_length = 0, frame_stride = 1;  // 0: the config's
  std::string checkpoint = "last";
  int centroid_window = 10;
  std::uint64_t seed = 1;
  int threads = 1;
  bool show_progress = true;
  std::int64_t interrupt_after_batches = -1;  // test hook, see TrainOptions
};

struct PredictorRun {
  const io::GraspSamples* train = nullptr;
  const io::GraspSamples* test = nullptr;
  std::filesystem::path model_dir;  // where a trained network keeps its checkpoints (resumes from them)
  Provenance provenance;
};

struct Predictor {
  std::string name;
  bool needs_images = false;
  // Fills `info` (epochs, best epoch, resumed, config, ...).
  std::function<Eigen::MatrixXf(const PredictorSettings&, const PredictorRun&, nlohmann::json* info)> predict;
};

// Every predictor this build has, and every name a build with libtorch would have.
const std::vector<Predictor>& Predictors();
std::vector<std::string> KnownPredictorNames();
// UsageError for an unknown name, or a libtorch network in a build without it.
const Predictor& FindPredictor(const std::string& name);

}  // namespace handpose::experiment
