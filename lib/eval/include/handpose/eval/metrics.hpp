// Per-frame metrics of the grasp networks (thesis §6.6, §7.3, §8.2) from N×C likelihoods
// (rows = frames of `samples`, columns = idle + grasp classes) and the samples' labels and
// trial structure. A frame's prediction is its argmax. Times are seconds (curves' x values
// before the touching point are <= 0 s); a grasp instance is a maximal run of frames of one
// trial with the same non-idle label.
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "handpose/io/grasp_samples.hpp"
#include "handpose/report/stats.hpp"

namespace handpose::eval {

// Throws InputError unless likelihoods is samples.size() × num_classes and finite.
void CheckLikelihoods(const Eigen::MatrixXf& likelihoods, const io::GraspSamples& samples, const std::string& what);

std::vector<std::int32_t> Argmax(const Eigen::MatrixXf& likelihoods);  // first maximum on ties

// Error over all frames and grasp error over the frames labelled as a grasp (label != 0).
// NaN where there are no (grasp) frames.
struct ErrorRates {
  double error = 0, grasp_error = 0;
  std::int64_t frames = 0, grasp_frames = 0;
};
ErrorRates ComputeErrors(std::span<const std::int32_t> labels, std::span<const std::int32_t> predicted);

// Error of a uniform random guess over C classes: 1 - 1/C (thesis: 0.83 for 6, 0.8 for 5).
double ChanceError(int num_classes);

// C×C counts, rows = true class, columns = predicted class; and the row-normalised matrix
// (each row sums to 1; a class without frames gets a row of NaN).
Eigen::MatrixXd ConfusionCounts(std::span<const std::int32_t> labels, std::span<const std::int32_t> predicted, int num_classes);
Eigen::MatrixXd NormalizeRows(const Eigen::MatrixXd& counts);
// Confusion among the grasp classes only: over the frames labelled as a grasp, the most likely
// grasp class (idle's likelihood ignored). (C-1)×(C-1), row/column g-1 = grasp class g. This is
// what the task experiment co-clusters: which grasps a network mistakes for which, even where
// it would answer idle.
Eigen::MatrixXd GraspConfusionCounts(std::span<const std::int32_t> labels, const Eigen::MatrixXf& likelihoods);

// Likelihood each frame gives its true class; and the paired t-test of network a against b
// on it (thesis §6.6: combined vs hand image network, p < 0.001). t > 0 means a is higher.
std::vector<double> TrueClassLikelihood(const Eigen::MatrixXf& likelihoods, std::span<const std::int32_t> labels);
report::TTestResult CompareTrueClassLikelihood(const Eigen::MatrixXf& a, const Eigen::MatrixXf& b,
                                               std::span<const std::int32_t> labels);

struct GraspInstance {
  std::int64_t begin = 0, end = 0;  // rows [begin, end)
  std::int32_t label = 0, trial = 0, subject = 0;
  std::int64_t touch_row = -1;      // row of the touching point (frame_index == touch_frame), -1 unknown
};
std::vector<GraspInstance> GraspInstances(const io::GraspSamples& samples);

// Row of normalised step s of an instance: begin + floor((s + 0.5) · len / steps), with len
// the instance length, or the span begin..touch point (inclusive) when `to_touch`.
std::int64_t NormalisedRow(const GraspInstance& g, int step, int steps, bool to_touch = false);

// Mean likelihood (steps × C) over the instances of class `label` at each normalised step
// (Fig. 6.16 area plots; Fig. 8.3 with to_touch). Instances without a touch row are skipped
// when to_touch. `instances` receives how many were used.
Eigen::MatrixXd LikelihoodOverNormalisedTime(const io::GraspSamples& samples, const Eigen::MatrixXf& likelihoods,
                                             std::int32_t label, int steps = 50, bool to_touch = false,
                                             std::int64_t* instances = nullptr);

struct AccuracyCurve {
  std::vector<double> x;            // normalised step (0..steps-1) or time to the touching point (s, <= 0)
  std::vector<double> accuracy;     // NaN where count == 0
  std::vector<std::int64_t> count;  // instances contributing to each point
};
// Fraction of grasp instances predicted correctly at each of `steps` normalised steps (Fig. 6.17).
AccuracyCurve AccuracyOverNormalisedTime(const io::GraspSamples& samples, const Eigen::MatrixXf& likelihoods, int steps = 50);

// Accuracy at d = 0, 1, ... frames before each instance's touching point, for d · dt <=
// window_s, dt = the median frame interval of the samples (Fig. 6.18: 625 ms). A point
// counts the instances whose frame touch_row − d lies within the grasp; x = −d · dt.
AccuracyCurve AccuracyBeforeTouch(const io::GraspSamples& samples, const Eigen::MatrixXf& likelihoods,
                                  double window_s = 0.625);

// Seconds before the touching point from which on the accuracy stays >= threshold up to the
// touching point (the earliest point of the run of points >= threshold that ends at x = 0);
// NaN when the accuracy at the touching point itself is below. Curve x ascending, last x = 0.
double TimeAccuracyStaysAbove(const AccuracyCurve& before_touch, double threshold);

// Fraction of grasp instances whose touching-point frame is predicted correctly (§8.2), over
// all instances with a known touching point and per subject (index = subject, NaN if none).
struct TouchAccuracy {
  double accuracy = 0;
  std::int64_t instances = 0;
  std::vector<double> per_subject;
  std::vector<std::int64_t> per_subject_instances;
};
TouchAccuracy AccuracyAtTouch(const io::GraspSamples& samples, const Eigen::MatrixXf& likelihoods);

// Median time between consecutive frames of a trial (s); InputError when no trial has two frames.
double MedianFrameInterval(const io::GraspSamples& samples);

}  // namespace handpose::eval
