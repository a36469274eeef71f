// Streaming grasp prediction (thesis §6.5.2, §7.2): one raw input sample per frame (the
// model's channels: gaze relative to the object box in px + validity flag, or the VR hand
// vector and gaze point in mm) -> per-class likelihoods. kWindowed evaluates the trained
// model exactly (the LSTM over the last L samples from the zero state; shorter windows right
// after Reset(), i.e. at a trial start); kStreaming carries the LSTM state (one step per
// frame; equal to kWindowed while fewer than L+1 frames were fed). No heap allocation after
// construction; one instance per thread (the C ABI adds a lock).
#pragma once

#include <cstdint>
#include <memory>

#include <Eigen/Core>

#include "handpose/runtime/grasp_model.hpp"
#include "handpose/runtime/status.hpp"

namespace handpose::runtime {

enum class PredictionMode { kWindowed = 0, kStreaming = 1 };

class StreamingPredictor {
 public:
  StreamingPredictor(std::shared_ptr<const GraspModel> model, PredictionMode mode);

  // `sample`: num_channels values; `likelihoods` receives num_classes values (may be null).
  // kInput for a wrong sample size, NaN/inf in a used channel or a validity flag not 0/1;
  // the state is left unchanged then.
  Status Update(const float* sample, int num_channels, float* likelihoods);
  // Hand pose blended from the templates by the last likelihoods (linear; circular mean for
  // wrapping DOFs). kInvalidArgument without templates or before the first Update.
  Status GraspPose(double* pose) const;
  void Reset();  // a new trial: empty window / zero LSTM state

  const GraspModel& model() const { return *model_; }
  PredictionMode mode() const { return mode_; }
  std::int64_t frames() const { return frames_; }  // since Reset()
  const Eigen::VectorXf& likelihoods() const { return probs_; }
  const char* last_error() const { return error_; }

 private:
  Status Fail(Status status, const char* format, ...);
  void Step(const LstmLayerData& layer, const float* projected_input, Eigen::VectorXf& h, Eigen::VectorXf& c);
  void Head(const Eigen::VectorXf& h);

  std::shared_ptr<const GraspModel> model_;
  PredictionMode mode_;
  std::int64_t frames_ = 0;  // 64 bits: a 90 Hz session never wraps it
  int head_ = 0;  // ring slot of the newest sample (windowed)
  Eigen::VectorXf z_;                     // standardised sample
  Eigen::MatrixXf projected_;             // windowed: 4H x L cached W_ih0 z + b of each sample
  Eigen::MatrixXf layer_out_, layer_in_;  // windowed, deeper layers: H x L per step outputs
  std::vector<Eigen::VectorXf> h_, c_;    // per layer
  Eigen::VectorXf gates_, proj_, act_a_, act_b_, probs_;
  char error_[256] = {};
};

}  // namespace handpose::runtime
