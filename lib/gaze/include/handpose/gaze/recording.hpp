// A grasp recording on disk (egocentric video, eye-tracker export, grasp
// annotations, per-frame object boxes), described by a recording.toml
// (docs/gaze-analysis.md), loaded and cross-checked. Times: the gaze clock in
// seconds; annotation times are video time (seconds from frame 0) or frames.
#pragma once

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "handpose/gaze/video.hpp"
#include "handpose/io/annotations.hpp"
#include "handpose/eyetracking/gaze.hpp"

namespace handpose::gaze {

inline constexpr const char* kRecordingDescriptorName = "recording.toml";

struct GraspRecordingDescriptor {
  std::filesystem::path path;   // the recording.toml
  std::string trial, subject;   // trial defaults to the folder name, subject to ""
  std::string object;           // target object in the box file ("" = single object / per-grasp column)
  std::vector<std::string> class_names;  // grasp names, id = index + 1 (default: thesis fig. 6.2)
  double camera_hfov_deg = 60;  // scene camera, for fixation angles
  std::filesystem::path video, video_timestamps;
  std::optional<double> video_fps;
  double video_start_s = 0;     // gaze-clock time of frame 0 without a timestamps file
  std::filesystem::path gaze;
  std::string gaze_format;      // "" = detect; pupil | smi | tobii
  std::filesystem::path annotations, boxes;
  std::filesystem::path hand_masks;          // optional folder of per-frame masks
  std::string hand_mask_pattern = "{:06d}.png";  // fmt pattern of the frame index
};

// `path`: a recording.toml or a folder holding one. Relative paths resolve
// against the descriptor's folder. IoError when missing, ConfigError naming the
// file and key for unknown keys, wrong types or a missing video/gaze entry.
GraspRecordingDescriptor ReadGraspRecordingDescriptor(const std::filesystem::path& path);

// DIR/recording.toml, else every DIR/*/recording.toml and DIR/*/*/recording.toml,
// sorted. InputError when there is none.
std::vector<std::filesystem::path> FindGraspRecordings(const std::filesystem::path& dir);

struct RecordingLoadOptions {
  // Gaze samples outside the image: marked invalid by default (eye trackers report
  // them when the gaze leaves the scene camera's view; the count is logged). kError
  // refuses such a recording, naming the row (for data that should never leave the frame).
  io::OutOfFramePolicy out_of_frame = io::OutOfFramePolicy::kInvalidate;
  // Gaze running past the video end by more than this is an error (video shorter than the log).
  double max_gaze_overrun_s = 0.5;
};

struct GraspRecording {
  GraspRecordingDescriptor descriptor;
  VideoInfo video;
  io::GazeRecording gaze;                      // all samples (filtering is per analysis)
  io::GraspAnnotationSet annotations;          // this trial's grasps only
  std::vector<std::string> annotation_objects;  // per annotation: target object for the boxes
  io::ObjectBoxTrack boxes;                    // empty when the recording has none

  io::FrameSize frame_size() const { return {video.width_px, video.height_px}; }
  // An annotation value (seconds of video time, or a frame index) in the gaze clock.
  double AnnotationToClock(double value) const;
  // The frame whose time is nearest to a gaze-clock time (clamped to the video).
  std::int64_t NearestFrame(double clock_s) const;
  // The box of `object` at `frame`, or the nearest frame within `hold_frames` that has one.
  const io::ObjectBox* BoxNear(std::int64_t frame, const std::string& object, std::int64_t hold_frames) const;
};

// Reads everything the descriptor names and checks it against the video:
// InputError naming the file and frame/row when the video is shorter than the
// gaze log or the annotations, boxes lie outside the video, the annotations
// hold no grasp of this trial, or no gaze sample is valid.
GraspRecording LoadGraspRecording(const GraspRecordingDescriptor& descriptor, const RecordingLoadOptions& options = {});

}  // namespace handpose::gaze
