// The capture simulator of the estimation experiment (thesis §4.4): a training and a
// test session of a hand on an iPad 2 recorded by a 120 Hz Vicon (23 markers, model
// outputs) and a ~60 Hz touch log on its own drifting clock. Writes each session
// as a real one (docs/session-descriptor.md) and the ground truth apart
// (DIR/truth/<session>.h5, kind "handpose.synth_truth"). Model: docs/synth-estimation.md.
#pragma once

#include <array>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "handpose/core/provenance.hpp"
#include "handpose/io/formats.hpp"

namespace handpose::synth {

enum class MocapFormat { kC3d, kCsv, kBoth };
enum class TouchFormat { kTuio, kCsv };
MocapFormat ParseMocapFormat(const std::string& name);  // "c3d" | "csv" | "both"; UsageError
TouchFormat ParseTouchFormat(const std::string& name);  // "tuio" | "csv"; UsageError

// The training protocol's 10 finger combinations (bit f = kinematics::Finger f):
// all five; two of four; three of three; four of two (docs/synth-estimation.md).
const std::array<unsigned, 10>& TrainingCombinations();
inline constexpr int kTrainingTrials = 41;
inline constexpr int kTrainingPostures = 7083;  // full-combination touch frames at scale 1
inline constexpr int kTestKeptFrames = 2538;    // test frames in training combinations at scale 1
inline constexpr const char* kTruthFormat = io::kSynthTruthFormat;
inline constexpr int kTruthFormatVersion = io::kSynthTruthFormatVersion;

struct EstimationOptions {
  std::uint64_t seed = 1;
  double scale = 1.0;               // fraction of every trial's / the test's length, (0, 4]
  std::optional<double> offset_s;   // clock offset of both sessions; random when unset
  MocapFormat mocap_format = MocapFormat::kC3d;
  TouchFormat touch_format = TouchFormat::kTuio;
  std::vector<std::string> sessions = {"train", "test"};
  std::filesystem::path hand_model;  // empty: configs/hand/default-48dof.toml of this build
  std::string hand_model_name;       // what session.toml names ("" = the file's path)
  int threads = 1;
};

struct SessionSummary {
  std::string name;
  int mocap_frames = 0;
  int touch_frames = 0;         // all touch-log frames, empty ones included
  int contact_frames = 0;       // touch frames with >= 1 contact
  int protocol_frames = 0;      // train: full trial combination; test: >= 2 fingers in a training combination
  double offset_s = 0.0;
  double drift_ppm = 0.0;
  double duration_s = 0.0;      // mocap recording length
  int solves = 0;               // contact solves (hovering frames need none)
  double max_contact_error_mm = 0.0;
  std::vector<std::filesystem::path> files;
};

struct EstimationResult {
  std::vector<SessionSummary> sessions;
  double wall_s = 0.0;
};

// Simulates and writes DIR/<session>/{session.toml, mocap.c3d|csv, touch.osc|csv} and
// DIR/truth/<session>.h5 for every requested session. `provenance` (tool, commit, config,
// seed) is stamped where the format allows. Throws UsageError for bad options,
// IoError when DIR cannot be written.
EstimationResult SimulateEstimation(const EstimationOptions& options, const std::filesystem::path& out_dir,
                                    const Provenance& provenance);

// The default hand model file of this build (configs/hand/default-48dof.toml).
std::filesystem::path DefaultHandModelPath();

}  // namespace handpose::synth
