// Clock refinement from the paths of moving contacts (docs/sync.md §5): while a finger is
// down and moving, its touch samples (touch clock, tablet frame T) and its fingertip
// (mocap clock, tablet-plane coordinates) trace the same path, so the clock offset, the
// drift and the 2-D tablet transform are fitted jointly by robust (Huber) Gauss-Newton
// on the distances between each labelled touch sample and its fingertip, interpolated
// (cubic Hermite) at the sample's mocap time. Lengths cm, times s.
#pragma once

#include <array>
#include <string>
#include <vector>

#include <Eigen/Core>

namespace handpose::sync {

struct TrajectorySample {
  double touch_time_s = 0.0;
  int finger = -1;                                 // 0..4 (its label)
  Eigen::Vector2d xy_cm = Eigen::Vector2d::Zero();  // touch position in T
};

// Fingertip paths: row i = mocap frame i at time i / rate_hz, columns 2f, 2f+1 = finger
// f's plane coordinates (cm); NaN where unknown.
struct FingertipPaths {
  double rate_hz = 0.0;
  Eigen::MatrixXd uv_cm;
  // Optional (empty, or frames x 30): per finger the 2 x 3 map (row-major, columns 6f..6f+5)
  // from a point's coordinates in the finger's distal segment frame to its plane (u, v)
  // offset, i.e. the first two rows of tablet_from_segment rotation. With it the fit
  // carries one constant offset per finger in that segment frame (the touch centroid of
  // the pad vs. the tracked fingertip point, which turns with the finger).
  Eigen::MatrixXd segment_rows;
};

// Catmull-Rom (cubic Hermite, central-difference tangents; one-sided at unknown
// neighbours) position and velocity (cm/s) of `finger` at mocap time `t_s`. False when
// either bracketing frame is unknown or t is outside the recording.
bool InterpolatePath(const FingertipPaths& paths, int finger, double t_s, Eigen::Vector2d* position_cm,
                     Eigen::Vector2d* velocity_cm_s);

// Velocity (cm/s) of `finger` around mocap time t from frames that the interpolation of
// the interval [i, i+1] holding t does not use: the least-squares slope of the known
// frames i-k..i-2 and i+3..i+1+k (k = reach_frames >= 2; at least one on each side). The
// fit's Jacobian must not share noise with the interpolated position: a velocity from the
// same frames correlates with their noise (errors in variables), and because a 60 Hz log
// meets a 120 Hz recording at an almost fixed phase, that correlation does not average
// out and biases the offset by milliseconds. False when a frame is unknown.
bool PathChordVelocity(const FingertipPaths& paths, int finger, double t_s, int reach_frames,
                       Eigen::Vector2d* velocity_cm_s);

struct TrajectoryFitOptions {
  double huber_k = 1.5;            // in robust residual standard deviations
  int max_iterations = 30;
  int velocity_reach_frames = 8;   // PathChordVelocity's k (+-75 ms at 120 Hz)
  bool fit_drift = true;
  double drift_prior_ppm = 50.0;   // Gaussian prior sd of the drift (0 = none), as in the event fit
  bool per_finger_offsets = true;  // one translation per finger (touch centroid vs. fingertip), else one for all
  bool segment_offsets = true;     // with paths.segment_rows: one offset per finger in its segment frame
  double segment_offset_prior_cm = 0.3;  // its Gaussian prior sd per axis (it is partly collinear with the translations)
  double moving_speed_cm_s = 1.0;  // a sample "moves" (carries timing) above this fingertip speed
  // Faster fingertips (at the starting clock) are left out: scrubbing moves at a few
  // cm/s, while a path this fast is a landing, a lift or a tracking glitch whose
  // curvature makes the timing unreliable.
  double max_speed_cm_s = 30.0;
  int min_moving_samples = 120;    // fewer: not fitted (ok = false)
  double cluster_block_s = 1.0;    // error clusters: consecutive samples within this span (standard errors)
  double cluster_gap_s = 0.3;      // ... a pause longer than this starts a new cluster
  double max_change_s = 0.03;      // a fit moving the clock further than this (mid-log) is refused
  int min_clusters = 15;           // fewer independent clusters: refused (its standard error is not trustworthy)
};

struct TrajectoryFit {
  bool ok = false;
  std::string reason;              // why not ok
  double offset_s = 0.0, drift_ppm = 0.0;
  double offset_se_s = 0.0, drift_se_ppm = 0.0;
  // The clock where the data are (docs/sync.md §5, "Where the clock is scored"): offset_s
  // is the clock at t_touch = 0, often tens of seconds outside the contacts, where the
  // drift's uncertainty is extrapolated into it. At the timing-information-weighted mean
  // touch time of the fitted samples the offset and drift errors are nearly uncorrelated:
  // reference_offset_s = offset_s + drift_ppm 1e-6 reference_touch_time_s, with its SE.
  double reference_touch_time_s = 0.0, reference_offset_s = 0.0, reference_offset_se_s = 0.0;
  double rotation_rad = 0.0;                    // plane_uv = R(rotation) * xy + translation (+ finger offset)
  Eigen::Vector2d translation_cm = Eigen::Vector2d::Zero();  // sample-weighted mean of the finger translations
  std::array<Eigen::Vector2d, 5> finger_offset_cm{};         // each finger's translation minus the mean
  std::array<Eigen::Vector3d, 5> segment_offset_cm{};        // per finger in its segment frame (0 when not fitted)
  std::array<int, 5> finger_samples{};
  int samples = 0, used_samples = 0, moving_samples = 0, inliers = 0, clusters = 0, iterations = 0;
  double robust_sigma_mm = 0.0;    // per-axis residual sd (from the median distance)
};

// `offset0_s`, `drift0_ppm`, `rotation0_rad`, `translation0_cm`: the starting clock and
// 2-D map (the event fit, the centroid tablet fit). Samples whose bracketing frames are
// unknown are left out. Never throws on a poorly conditioned problem: ok = false with a
// reason (too few moving samples, singular system, clock moved too far).
TrajectoryFit FitClockToTrajectories(const FingertipPaths& paths, const std::vector<TrajectorySample>& samples,
                                     double offset0_s, double drift0_ppm, double rotation0_rad,
                                     const Eigen::Vector2d& translation0_cm, const TrajectoryFitOptions& options);

}  // namespace handpose::sync
