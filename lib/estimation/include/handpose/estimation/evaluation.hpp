// The chapter-4 experiment (§4.4): train every method on one session, estimate every test
// frame with ground-truth labels and with estimated labels (per frame, and streaming),
// and collect wrist distance (cm), mean joint-angle error (deg), labelling accuracy per
// number of contacts, per-pose timings, PCB IK error per iteration, output smoothness.
// Frames with fewer than 2 contacts or a finger combination not recorded in training are
// left out, as in the thesis's ground-truth set. Reporting lives in handpose-crossval.
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "handpose/estimation/polynomial_encoder.hpp"
#include "handpose/estimation/pose_database.hpp"
#include "handpose/estimation/synergy_ik.hpp"
#include "handpose/estimation/training_set.hpp"

namespace handpose::estimation {

inline constexpr const char* kLabelsGiven = "labels_given";
inline constexpr const char* kLabelsEstimated = "labels_estimated";
inline constexpr const char* kLabelsStreaming = "labels_streaming";

struct EvaluationOptions {
  std::vector<std::string> methods = {"linear", "quadratic", "cubic", "nn", "pcb_ik", "ceres_ik"};
  double lifted_value_in = -1.0;
  double ridge_lambda = 0.0;
  PoseSpaceOptions pose_space;
  PcbIkOptions pcb;
  CeresIkOptions ceres;
  int timing_repeats = 21;        // the reported time is the median over repeats
  int timing_frames = 200;        // frames per timing repeat (fewer for the IK methods)
  int trace_iterations = 200;     // Figure 4.3
  int trace_frames = 300;
  // A finger combination counts as recorded in training when it holds at least this share
  // of the training frames with contact. Staggered landings and lift-offs pass through
  // other combinations for a few frames (< 50 ms per trial); the thesis's 10 recorded
  // combinations hold ~10 % each (>= one trial of 41, ~2.4 %). 0 keeps every combination seen.
  double min_combination_share = 0.01;
  // Encodings are also refitted on a random (1 - f) of the training frames and scored on
  // the other f, labels given: error within the training distribution, beside the test
  // error across sessions (over- vs under-fitting). 0 skips it.
  double holdout_fraction = 0.2;
  std::uint64_t seed = 1;
  std::string Validate() const;
};

struct ModeResult {
  std::vector<double> wrist_cm, joint_angle_deg;  // per evaluated frame
  std::vector<int> label_correct;                 // 1/0 per frame (estimated modes only)
  Eigen::MatrixXd poses;                          // estimates, one row per evaluated frame
};

struct MethodResult {
  std::string name;
  std::map<std::string, ModeResult> modes;  // kLabelsGiven, kLabelsEstimated, kLabelsStreaming
  double time_per_pose_ms = 0;      // labels given, median over repeats
  double time_per_frame_labelling_ms = 0;  // generate and test included (labels estimated)
  int relabels_streaming = 0;
};

struct HoldoutResult {
  int train_frames = 0, holdout_frames = 0;
  double wrist_cm = 0, joint_angle_deg = 0;  // means over the held-out frames
};

struct EvaluationResult {
  std::vector<int> frames;          // test rows evaluated (into the concatenated test set)
  std::vector<int> num_contacts;    // per evaluated frame
  std::vector<int> down_mask;       // per evaluated frame: bit f = finger f touches
  std::vector<int> trial;           // per evaluated frame (fold for LOTO)
  std::vector<double> time_s;
  Eigen::MatrixXd truth;            // true poses of the evaluated frames
  int skipped_too_few_contacts = 0;
  int skipped_unseen_combination = 0;  // absent from training or below min_combination_share
  std::map<int, int> train_combination_frames;  // down mask -> training frames (all with contact)
  std::map<int, int> skipped_combination_frames;  // down mask -> test frames left out for it (>= 2 contacts)
  int num_train_frames = 0;
  std::vector<MethodResult> methods;
  std::map<std::string, EncoderFitSummary> fit_summaries;  // per encoding (first fold for LOTO)
  std::map<std::string, HoldoutResult> holdout;  // per encoding (first fold for LOTO)
  std::map<int, double> explained_variance;  // contacts -> PCA variance ratio of 3k-3 components
  std::vector<int> trace_iterations;
  std::vector<double> trace_wrist_cm, trace_joint_angle_deg;  // PCB IK, labels given, mean per iteration
  int num_folds = 1;
  const MethodResult* Find(const std::string& name) const;
};

// Throws InputError if the training set has no usable frame, ConfigError for bad options.
EvaluationResult EvaluateMethods(const kinematics::HandModel& model, const TrainingSet& train, const TrainingSet& test,
                                 const EvaluationOptions& options);
// Leave one trial out within `session`: each trial is the test set of the methods trained
// on the others; per-frame results are concatenated over folds.
EvaluationResult EvaluateLeaveOneTrialOut(const kinematics::HandModel& model, const TrainingSet& session,
                                          const EvaluationOptions& options);

// Mean absolute frame-to-frame change between consecutive evaluated frames of one trial:
// over the joint angles (deg) and of the wrist position (cm).
struct Smoothness {
  double joint_angle_deg = 0;
  double wrist_cm = 0;
};
Smoothness MeasureSmoothness(const PoseLayout& layout, const Eigen::MatrixXd& poses, const std::vector<int>& frames,
                             const std::vector<int>& trial);

}  // namespace handpose::estimation
