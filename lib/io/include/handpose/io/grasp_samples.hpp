// Grasp-prediction samples (format "handpose.grasp_samples", docs/data-format.md): one row
// per video/VR frame with its label (0 = idle, 1..K grasps), trial/subject/object, optional
// images (RGB uint8), gaze relative to the target object's box (px) and VR hand/gaze vectors
// (mm, the Leap/headset tracking frame). Sliding windows are never stored: they are index
// ranges within a trial.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "handpose/core/provenance.hpp"
#include "handpose/io/formats.hpp"

namespace handpose::io {

inline constexpr int kVrHandDims = 24;  // wrist, palm, palm + normal, 5 fingertips (x, y, z)

// Rows of one trial are contiguous and ordered by frame_index (ValidateGraspSamples).
struct GraspSamples {
  std::vector<std::string> class_names;   // [0] = "idle"; label values index this
  std::vector<std::string> trial_names, subject_names, object_names;
  std::vector<std::int32_t> label, trial, subject, object;  // per frame; indices into names
  std::vector<std::int32_t> frame_index;  // within the trial, increasing
  std::vector<std::int32_t> touch_frame;  // the trial's touching-point frame_index, -1 unknown
  std::vector<double> time_s;             // per frame, non-decreasing within a trial

  // Images, N×H×W×3 RGB, row-major; empty when the dataset has none (gaze-only, VR).
  int image_height = 0, image_width = 0;
  std::vector<std::uint8_t> image;
  int crop_height = 0, crop_width = 0;
  std::vector<std::uint8_t> hand_crop;

  // N×2 gaze minus the upper-left corner of the target object's box (image px), with a
  // validity mask (0 = no gaze or no box); empty when absent.
  Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> gaze_rel;
  std::vector<std::uint8_t> gaze_valid;
  // VR: N×24 hand vector (io::Leap24DVector order) and N×3 gaze point (mm); empty when absent.
  Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> vr_hand, vr_gaze;

  Provenance provenance;
  std::string source;  // the file it was read from (for error messages); "" in memory

  std::int64_t size() const { return static_cast<std::int64_t>(label.size()); }
  int num_classes() const { return static_cast<int>(class_names.size()); }
  bool has_images() const { return !image.empty(); }
  bool has_crops() const { return !hand_crop.empty(); }
  bool has_gaze() const { return gaze_rel.rows() > 0; }
  bool has_vr() const { return vr_hand.rows() > 0; }
};

// A trial's rows [begin, end).
struct TrialSpan {
  std::int32_t trial = 0;
  std::int64_t begin = 0, end = 0;
};

// Throws InputError (naming `samples.source` or "<memory>", the dataset and the row) for
// inconsistent lengths, out-of-range indices, non-contiguous or unordered trials, a subject
// that changes within a trial, time going backwards, or non-finite gaze/VR values.
void ValidateGraspSamples(const GraspSamples& samples);

std::vector<TrialSpan> TrialSpans(const GraspSamples& samples);

// The rows of the window of length `length` ending at `row`, oldest first. Windows never
// cross trial boundaries: a frame with fewer than length-1 predecessors in its trial gets a
// SHORTER window starting at the trial's first row (no padding, see docs/data-format.md).
struct WindowRange {
  std::int64_t begin = 0, end = 0;  // rows [begin, end), end = row + 1
};
std::vector<WindowRange> Windows(const GraspSamples& samples, int length);

// Rows where keep[row] (trials stay contiguous and ordered; frame_index gaps appear where
// rows were dropped). Name tables and class names are kept, so indices keep their meaning
// across subsets. The one place that copies a row's fields (with Concatenate).
GraspSamples SelectRows(const GraspSamples& samples, const std::vector<bool>& keep);

// Rows whose trial satisfies `keep_trial[trial]`, whole trials only (windows stay valid).
GraspSamples SelectTrials(const GraspSamples& samples, const std::vector<bool>& keep_trial);

// The rows of several sample sets in one (e.g. one VR recording per file): name tables are
// merged by name; class names must be equal and trial names distinct (InputError otherwise).
// Images, crops, gaze and VR columns are kept when every part has them, else dropped.
GraspSamples Concatenate(const std::vector<GraspSamples>& parts);

struct ReadGraspOptions {
  bool images = true;  // false skips /frames/image and /frames/hand_crop (gaze/VR networks)
};
void WriteGraspSamples(const std::filesystem::path& path, const GraspSamples& samples);
// Validates after reading. Accepts a file or a folder holding samples.h5.
GraspSamples ReadGraspSamples(const std::filesystem::path& path, const ReadGraspOptions& options = {});
std::filesystem::path ResolveGraspSamplesPath(const std::filesystem::path& file_or_dir);

}  // namespace handpose::io
