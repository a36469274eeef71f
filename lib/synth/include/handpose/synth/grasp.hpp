// Simulators of the grasp-prediction experiments (thesis ch. 5-7): bottles (§6.2), stick
// (§6.7), tasks (§6.8) and VR (§7.1). Each writes RECORDINGS as the real devices would
// (egocentric MJPG video, Pupil gaze export or VR gaze CSV, Leap playback JSON, annotation
// and object-box CSVs, recording.toml: docs/grasp-recordings.md) and the ground truth apart
// under DIR/truth/ (kind "handpose.synth_grasp_truth"). Model and parameters: docs/synth-grasp.md.
#pragma once

#include <cstdint>
#include <filesystem>
#include <map>
#include <string>
#include <string_view>
#include <vector>

#include "handpose/core/provenance.hpp"
#include "handpose/io/formats.hpp"

namespace handpose::synth {

enum class GraspExperiment { kBottles, kStick, kTasks, kVr };
GraspExperiment ParseGraspExperiment(const std::string& name);  // UsageError for an unknown name
std::string_view ToString(GraspExperiment experiment);

inline constexpr const char* kGraspTruthFormat = io::kSynthGraspTruthFormat;
inline constexpr int kGraspTruthFormatVersion = io::kSynthGraspTruthFormatVersion;
using io::kGraspRecordingFormat;  // lib/gaze reads it
using io::kVrGraspRecordingFormat;

struct GraspOptions {
  GraspExperiment experiment = GraspExperiment::kBottles;
  std::uint64_t seed = 1;
  // Fraction of the protocol's grasp sets (bottles/stick/vr: sets of all grasps; tasks:
  // tasks), at least one set; every class always occurs.
  double scale = 1.0;
  std::filesystem::path params;     // empty: configs/synth/grasp-<experiment>.toml of this build
  std::filesystem::path hand_model;  // empty: configs/hand/default-48dof.toml of this build
  int frame_width_px = 0, frame_height_px = 0;  // 0: the parameter file's
  bool video = true;                 // false: no video (gaze, annotations, boxes, truth only)
};

struct GraspRecordingSummary {
  std::string name, subject;
  std::vector<std::string> objects;
  int trials = 0;
  std::int64_t frames = 0;        // video frames (VR: Leap frames)
  std::int64_t gaze_samples = 0;
  std::vector<std::int64_t> class_frames;  // [0] idle, then per annotated class
  std::uintmax_t bytes = 0;
  std::vector<std::filesystem::path> files;
};

struct GraspResult {
  std::string experiment;
  std::vector<std::string> class_names;  // [0] = "idle"
  std::vector<GraspRecordingSummary> recordings;
  std::int64_t frames = 0;
  std::vector<std::int64_t> class_frames;
  std::uintmax_t bytes = 0;  // everything written, truth included
  double wall_s = 0;
  double gaze_lead_mean_s = 0;  // over trials whose gaze went to the grasp site
};

// Writes DIR/experiment.toml, DIR/<recording>/... and DIR/truth/<recording>.h5. Throws
// UsageError (bad options), ConfigError (bad parameter file), IoError (cannot write).
GraspResult SimulateGrasp(const GraspOptions& options, const std::filesystem::path& out_dir,
                          const Provenance& provenance);

std::filesystem::path DefaultGraspParamsPath(GraspExperiment experiment);

}  // namespace handpose::synth
