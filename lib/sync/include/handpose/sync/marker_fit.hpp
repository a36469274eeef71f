// Fitting the hand model to optical markers per frame (Ceres): robust (Huber) loss,
// joint limits as bounds, warm start from the previous frame; marker placement
// offsets and one bone scale calibrated once per subject on a segment of frames.
// Invisible markers never enter a fit. Mocap positions mm in, cm inside.
#pragma once

#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "handpose/mocap/mocap.hpp"
#include "handpose/kinematics/hand_model.hpp"

namespace handpose::sync {

// Which recording label is which point of the skeleton: a joint and an offset (cm,
// that joint's frame) -- the initial guess that calibration refines.
struct MarkerMapEntry {
  std::string label;  // in the recording
  int joint = -1;
  Eigen::Vector3d offset_cm = Eigen::Vector3d::Zero();
  bool root_cluster = false;  // rigid with the root: used to initialise the root pose
};
struct MarkerMap {
  std::string name;
  std::vector<MarkerMapEntry> entries;
};

// configs/markers/*.toml:  name = "..."; [[marker]] label, joint | site, offset_cm.
// `site` names a marker site of the model (its joint and offset; offset_cm then adds
// to it). Throws ConfigError naming file, entry and key.
MarkerMap ReadMarkerMap(const std::filesystem::path& path, const kinematics::HandModel& model);
// The model's own marker sites matched by label (after `rename`: file label -> site).
MarkerMap MarkerMapFromModel(const kinematics::HandModel& model, const std::vector<std::string>& labels,
                             const std::map<std::string, std::string>& rename);

struct MarkerFitOptions {
  double huber_cm = 1.0;          // robust loss scale
  int calibration_first = 0;      // calibration segment (recording frames)
  int calibration_frames = 40;    // frames used, spread evenly over the segment
  int calibration_span = 400;     // segment length in frames
  double offset_prior_cm = 1.0;   // sd of the placement offsets' prior
  double scale_prior = 0.1;       // sd of the bone scale's prior around 1
  bool calibrate = true;
  int max_iterations = 30;
  int min_markers = 6;            // fewer visible mapped markers: the frame is not fitted
};

struct MarkerFitResult {
  std::vector<Eigen::VectorXd> poses;  // per fitted frame; empty vector when not fitted
  Eigen::VectorXd rms_mm;              // per frame: RMS marker residual (NaN when not fitted)
  Eigen::VectorXi markers_used;        // per frame
  double scale = 1.0;
  std::vector<Eigen::Vector3d> offsets_cm;  // per map entry, calibrated (incl. the initial offset)
  double calibration_rms_mm = 0.0;
  int fitted_frames = 0;
};

// Fits frames [first, first + count) (count -1: to the end). Throws InputError when
// fewer than 3 root-cluster markers are mapped or the calibration segment has no
// usable frame.
MarkerFitResult FitMarkers(const kinematics::HandModel& model, const io::MocapRecording& recording,
                           const MarkerMap& map, const MarkerFitOptions& options, int first = 0, int count = -1);

// Marker world positions (cm) of a pose with the calibrated scale/offsets (tests, residuals).
Eigen::Matrix3Xd PredictMarkers(const kinematics::HandModel& model, const MarkerMap& map,
                                const Eigen::VectorXd& pose, double scale,
                                const std::vector<Eigen::Vector3d>& offsets_cm);

}  // namespace handpose::sync
