// Training and inference of the grasp networks (thesis §6.5 hand image / gaze / combined,
// §7.2 VR). Inputs are io::GraspSamples; outputs are per-frame likelihoods over idle + the K
// grasp classes. A model folder (docs/prediction.md) holds weights, config.toml, model.json
// (class names, preprocessing, provenance) and log.csv. No libtorch in this header.
#pragma once

#include <cstdint>
#include <filesystem>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "handpose/core/provenance.hpp"
#include "handpose/io/grasp_samples.hpp"
#include "handpose/prediction/config.hpp"

namespace handpose::prediction {

struct TrainOptions {
  NetworkConfig config;
  std::uint64_t seed = 1;
  int threads = 1;                       // torch intra-op threads (set, not inherited)
  std::filesystem::path out_dir;         // the model folder
  bool resume = false;                   // continue from out_dir's partial/last checkpoint
  std::filesystem::path feature_cache;   // frozen-backbone features; "" = out_dir/features.h5
  Provenance provenance;                 // tool, config, inputs: filled by the caller
  bool show_progress = true;
  // Test hook: raise Interrupted (as SIGINT would) once this many batches of the run have
  // been done, after saving the partial checkpoint. -1 = never.
  std::int64_t interrupt_after_batches = -1;
};

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

struct EpochMetrics {
  int epoch = 0;  // 1-based
  double train_loss = kNaN, train_accuracy = kNaN;
  double val_loss = kNaN, val_error = kNaN, val_grasp_error = kNaN;  // NaN without validation
  double learning_rate = kNaN;  // after the epoch's last step
  double samples_per_s = kNaN, seconds = kNaN;  // the epoch's batches only
  double validation_seconds = kNaN;  // validation pass after the epoch (NaN without validation)
  double checkpoint_seconds = kNaN;  // writing the best, last and resume archives
};

struct FeatureCacheStats {
  std::int64_t hits = 0, misses = 0;
  std::string key;  // the cache group
  std::int64_t feature_dims = 0;  // per frame, both images
};

struct TrainResult {
  std::filesystem::path model_dir;
  std::vector<EpochMetrics> history;
  int best_epoch = 0;  // lowest validation loss (training loss without validation)
  bool resumed = false;
  FeatureCacheStats feature_cache;  // frozen backbones: training-set lookups
};

// Trains on `train` (validated: every class present, finite inputs) with per-epoch
// validation on `val` when given; writes best/last checkpoints after every epoch. Throws
// InputError/ConfigError for bad data, Interrupted after saving a resumable partial state.
TrainResult TrainNetwork(const TrainOptions& options, const io::GraspSamples& train,
                         const io::GraspSamples* val);

// A trained network ready for inference (shared, immutable).
class TrainedModel {
 public:
  struct Impl;
  explicit TrainedModel(std::shared_ptr<const Impl> impl) : impl_(std::move(impl)) {}
  const NetworkConfig& config() const;
  const std::vector<std::string>& class_names() const;
  const std::filesystem::path& dir() const;
  const Impl& impl() const { return *impl_; }

 private:
  std::shared_ptr<const Impl> impl_;
};

// `checkpoint`: "best" or "last". Throws InputError naming the file for a missing or
// inconsistent folder.
TrainedModel LoadTrainedModel(const std::filesystem::path& dir, const std::string& checkpoint = "best");

struct PredictOptions {
  bool streaming = false;  // LSTM state carried across a trial's frames (reset at its start)
  int threads = 1;
  std::filesystem::path feature_cache;  // "" = the model folder's features.h5
  // Frames per forward pass. Larger batches gain nothing on CPU and, for the image networks,
  // allocate ~130 MB of fresh activations per layer at 256 frames, which page faults made
  // slower than training itself (measured; docs/prediction.md).
  int batch_size = 32;
};
// N×C likelihoods (softmax), rows in the order of `samples`. Class names must match the model's.
Eigen::MatrixXf Predict(const TrainedModel& model, const io::GraspSamples& samples,
                        const PredictOptions& options = {});

// Per-frame argmax errors (thesis §6.6): over all frames, and over frames labelled as a grasp.
struct ErrorRates {
  double error = kNaN, grasp_error = kNaN;
  std::int64_t frames = 0, grasp_frames = 0;
};
ErrorRates ScoreLikelihoods(const Eigen::MatrixXf& likelihoods, const io::GraspSamples& samples);

// Windowed (L steps per frame) against streaming (one step per frame) inference of the same
// model on the same samples: both error rates and the likelihood differences.
struct StreamingComparison {
  ErrorRates windowed, streaming;
  double max_abs_diff = kNaN, mean_abs_diff = kNaN;
  double argmax_agreement = kNaN;  // fraction of frames with the same predicted class
};
StreamingComparison CompareStreaming(const TrainedModel& model, const io::GraspSamples& samples,
                                     int threads = 1);

// Frozen-backbone features of every frame (full frame ++ hand crop), cached in `cache_path`
// keyed by backbone, weights sha256, preprocessing and each frame's pixel sha256. Crossval
// calls this once before running folds in parallel (one writer per cache file).
FeatureCacheStats WarmFeatureCache(const NetworkConfig& config, const io::GraspSamples& samples,
                                   const std::filesystem::path& cache_path, int threads = 1);

}  // namespace handpose::prediction
