// Gaze preprocessing for the grasp predictors (thesis §6.5.2): drop
// low-confidence samples, resample to video frame times, express gaze relative
// to the object's bounding box, and index windows of the last L frames.
// Positions are canonical normalised image coordinates (gaze.hpp) or pixels.
#pragma once

#include <Eigen/Core>

#include <cstddef>
#include <cstdint>
#include <limits>
#include <vector>

#include "handpose/io/annotations.hpp"
#include "handpose/eyetracking/gaze.hpp"

namespace handpose::gaze {

inline constexpr double kPupilMinConfidence = 0.6;      // Pupil Labs' recommended threshold
inline constexpr std::size_t kGazeWindowLength = 50;    // thesis §6.5.2
inline constexpr std::size_t kTaskGazeWindowLength = 13;  // thesis §6.8.2 (shorter task grasps)

// A copy without the samples that are invalid or below `min_confidence`; the
// count removed is appended to the copy's repair log.
io::GazeRecording DropLowConfidence(const io::GazeRecording& recording, double min_confidence = kPupilMinConfidence);

// first + k / fps for k in [0, n).
std::vector<double> UniformFrameTimes(double first_frame_s, double fps, std::size_t num_frames);

enum class FrameResampling {
  // Mean of the usable samples whose nearest frame is this one, i.e. inside
  // [midpoint to the previous frame, midpoint to the next frame); the first
  // and last frames extend by half their neighbouring interval.
  kIntervalMean,
  // The usable sample nearest to the frame time, if within max_gap_s.
  kNearestValid,
};

struct FrameResampleOptions {
  FrameResampling method = FrameResampling::kIntervalMean;
  double min_confidence = kPupilMinConfidence;  // usable: valid and confidence >= this
  // kNearestValid only: largest |sample - frame| accepted; <= 0 means the
  // frame's own interval (as kIntervalMean), so both methods miss the same frames.
  double max_gap_s = 0;
};

struct FrameGaze {
  double time_s = 0;  // the frame time, in the gaze recording's clock
  Eigen::Vector2d position_norm{Eigen::Vector2d::Constant(std::numeric_limits<double>::quiet_NaN())};
  bool missing = true;        // no usable sample for this frame
  std::size_t num_samples = 0;  // samples averaged (or 1 for nearest)
};

// `frame_times_s`: strictly increasing, at least two, in the recording's clock
// (map video times with DeviceTimeFromVideoTime first). Throws InputError
// otherwise. O(samples + frames).
std::vector<FrameGaze> ResampleToFrames(const io::GazeRecording& recording, const std::vector<double>& frame_times_s,
                                        const FrameResampleOptions& options = {});

// Gaze (canonical normalised) relative to the box's upper-left corner, in
// pixels, or in box widths/heights when `normalise_by_box_size`.
Eigen::Vector2d GazeRelativeToBox(const Eigen::Vector2d& gaze_norm, const io::ObjectBox& box, const io::FrameSize& frame,
                                  bool normalise_by_box_size = false);

struct BoxRelativeOptions {
  std::string object;              // which object's boxes ("" when the file has no object column)
  bool normalise_by_box_size = false;
  // A frame without a box reuses the last box up to this many frames back
  // (the detector drops the box under occlusion, thesis §6.5.2); 0 = never.
  std::size_t max_hold_frames = 0;
};

struct RelativeGaze {
  Eigen::Vector2d position{Eigen::Vector2d::Constant(std::numeric_limits<double>::quiet_NaN())};
  bool missing = true;    // gaze missing, or no box (after holding)
  bool box_held = false;  // an earlier frame's box was used
};

// per_frame[k] belongs to video frame first_frame + k.
std::vector<RelativeGaze> GazeRelativeToBoxes(const std::vector<FrameGaze>& per_frame, std::int64_t first_frame,
                                              const io::ObjectBoxTrack& boxes, const io::FrameSize& frame,
                                              const BoxRelativeOptions& options = {});

// Index range [begin, end) of the last `length` frames ending at `target`
// (inclusive): the input to predict frame `target`.
struct FrameWindow {
  std::size_t target = 0;
  std::size_t begin = 0;
  std::size_t end = 0;
  std::size_t size() const { return end - begin; }
};

struct WindowOptions {
  std::size_t length = kGazeWindowLength;
  // true: the first length-1 frames get shorter windows starting at 0 (the
  // caller pads); false: they get none, and windows start at target length-1.
  bool allow_partial = true;
};

std::vector<FrameWindow> SlidingWindows(std::size_t num_frames, const WindowOptions& options = {});

// Number of missing frames inside a window (for rejecting sparse windows).
std::size_t CountMissing(const FrameWindow& window, const std::vector<FrameGaze>& per_frame);

}  // namespace handpose::gaze
