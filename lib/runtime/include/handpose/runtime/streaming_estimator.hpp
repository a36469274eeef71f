// Streaming hand-pose estimation from touch frames (thesis §4.2.2): contacts in device units
// (inches, raw pixels or raw normalised coordinates of the model's device) with the device's
// contact ids. Labels (contact -> finger) are found by generate and test over all finger
// assignments against the pose database only when a contact id without a label appears;
// otherwise every id keeps its finger. Output: the absolute pose (wrist in the tablet frame T,
// cm; angles rad). After construction Update() allocates nothing. One instance per thread
// (the C ABI adds a lock); many instances may share one EstimationModel.
#pragma once

#include <array>
#include <cstdint>
#include <memory>

#include <Eigen/Core>

#include "handpose/runtime/estimation_model.hpp"

namespace handpose::runtime {

struct Contact {
  std::int64_t id = -1;  // device touch id; -1: unknown (forces a relabel every frame)
  double x = 0.0, y = 0.0;
};

struct FrameInfo {
  int num_contacts = 0;
  bool relabelled = false;     // generate and test ran in this frame
  int candidates = 0;          // assignments tested in this frame (0 when labels were kept)
  int frames_since_relabel = 0;
  // Labelling margin of the last relabel: 1 - d1/d2 with d1, d2 the squared pose-database
  // distances of the best and second-best assignment (0: ambiguous, -> 1: clear).
  double confidence = 0.0;
  double label_distance_sq = 0.0;  // d1
  std::array<std::int8_t, kFingers> finger{};  // finger of each input contact, -1 past num_contacts
};

class StreamingEstimator {
 public:
  explicit StreamingEstimator(std::shared_ptr<const EstimationModel> model);

  // `pose` receives num_dofs() values. Returns kOk, kNoContacts (pose untouched, labels
  // kept), or kInput / kInvalidArgument with last_error() saying why.
  Status Update(const Contact* contacts, int num_contacts, double* pose, FrameInfo* info = nullptr);
  // Known labels: positions in view inches, finger f touching where bit f of down_mask is set.
  Status EstimateLabelled(const double (&position_in)[kFingers][2], std::uint8_t down_mask, double* pose);
  void Reset();

  void set_units(InputUnits units) { units_ = units; }
  InputUnits units() const { return units_; }
  const EstimationModel& model() const { return *model_; }
  const char* last_error() const { return error_; }

 private:
  Status Fail(Status status, const char* format, ...);
  void EvaluateRelative(const double (&pos)[kFingers][2], std::uint8_t mask, double* origin, double* relative);
  void Features(const double (&pos)[kFingers][2], std::uint8_t mask, double* origin, double* phi) const;
  void MapAssignments(int num_assignments);

  std::shared_ptr<const EstimationModel> model_;
  InputUnits units_ = InputUnits::kInches;
  std::array<std::int64_t, kFingers> label_id_{};
  std::array<std::int8_t, kFingers> label_finger_{};
  int num_labels_ = 0;
  int frames_since_relabel_ = 0;
  double confidence_ = 0.0, label_distance_sq_ = 0.0;
  Eigen::MatrixXd phi_;              // features x 120: every assignment's phi(u)
  Eigen::MatrixXd wrap_correction_;  // wrapping DOFs x 120
  Eigen::MatrixXd rotated_;      // space_dim x 120: the poses in the KD-tree's frame
  std::array<double, 120> descent_bound_{};
  std::array<int, 120> order_{};
  Eigen::VectorXd scratch_;
  char error_[256] = {};
};

}  // namespace handpose::runtime
