// Grasp recordings -> handpose.grasp_samples (thesis §6.5): per video frame the
// label from the annotations, gaze resampled to the frame (low confidence
// dropped) relative to the target box's upper-left corner (px), the frame
// resized for the backbone and a hand crop around the segmentation centroid
// (uint8 RGB; mean subtraction belongs to the network). The VR path (§7.2)
// builds rows from a Leap recording and a 3-D gaze log. docs/gaze-analysis.md.
#pragma once

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "handpose/gaze/detector.hpp"
#include "handpose/gaze/recording.hpp"
#include "handpose/gaze/gaze_preprocess.hpp"
#include "handpose/io/grasp_samples.hpp"
#include "handpose/mocap/leap.hpp"

namespace handpose::gaze {

struct PrepareOptions {
  bool images = true;
  int image_size_px = 64;      // frames resized to a square (224 for VGG-19)
  int crop_size_px = 0;        // hand crop output size; 0 = image_size_px
  double crop_fraction = 0.5;  // crop side as a fraction of min(frame width, height)
  std::filesystem::path segmenter;  // HandSegmenter model; empty = no hand crops
  double min_confidence = kPupilMinConfidence;
  FrameResampling resampling = FrameResampling::kIntervalMean;
  std::size_t box_hold_frames = 0;  // reuse the last box this many frames (detector dropouts)
  RecordingLoadOptions load;
  // A Darknet detector instead of the recording's box file (both or neither).
  std::filesystem::path detector_cfg, detector_weights;
  int detector_class = 0;
  DetectorOptions detector;
};

struct PrepareSummary {
  std::int64_t frames = 0, grasp_frames = 0, gaze_valid_frames = 0;
  std::int64_t crops_without_hand = 0;  // crop centred on the last centroid (or the frame centre)
  std::int64_t detector_frames_without_box = 0;
  std::int64_t rejected_grasps = 0, rejected_rows = 0;  // annotations with a reject reason: left out
  std::vector<std::string> recordings;
};

// Labels per video frame: the annotation's grasp id for frames with begin <= t <= end
// (t the frame time, both ends inclusive), 0 (idle) elsewhere. The whole annotated
// span is the grasp, the touching point included: the thesis labels begin (the hand
// starts to move) to end (out of contact, §6.3; firm grasp for tasks, §6.8.1).
std::vector<std::int32_t> FrameLabels(const GraspRecording& recording);

// One trial per recording (rows in frame order). Recordings must have distinct
// trial names and the same class list.
io::GraspSamples PrepareGraspSamples(const std::vector<std::filesystem::path>& descriptors,
                                     const PrepareOptions& options = {}, PrepareSummary* summary = nullptr);
io::GraspSamples PrepareGraspSamples(const std::filesystem::path& descriptor, const PrepareOptions& options = {},
                                     PrepareSummary* summary = nullptr);

// --- VR (thesis ch. 7): Leap hand + headset 3-D gaze ---------------------------------

// CSV with a header: time_s, x_mm, y_mm, z_mm and optionally confidence (0..1),
// times in the Leap recording's clock. InputError naming file and line.
struct Gaze3dSample {
  double time_s = 0;
  Eigen::Vector3d point_mm = Eigen::Vector3d::Zero();
  double confidence = 1;
};
std::vector<Gaze3dSample> ReadGaze3dCsv(const std::filesystem::path& path);

struct VrRecordingInput {
  std::filesystem::path leap, gaze3d, annotations;  // annotations: seconds from the first Leap frame, or frames
  std::string trial, subject, object;
  std::vector<std::string> class_names;  // empty: thesis fig. 6.2
};

// A VR recording descriptor (recording.toml, format "handpose.vr_grasp_recording",
// docs/grasp-recordings.md): trial, subject, object, classes, [leap] file, [gaze3d] file,
// [annotations] file (paths relative to the descriptor). `path` is the file or its folder.
// ConfigError / IoError naming the file and key on unknown keys, a wrong format or
// missing files.
VrRecordingInput ReadVrRecordingDescriptor(const std::filesystem::path& path);

struct VrPrepareOptions {
  double fps = 30;          // row rate
  double max_gap_s = 0;     // nearest Leap frame / gaze sample accepted; <= 0: half a row interval
  double min_confidence = kPupilMinConfidence;
  io::Leap24DOptions leap;
};

// Rows on a uniform grid from the first Leap frame; a row without a usable hand
// vector or gaze point is left out (frame_index keeps the grid index).
io::GraspSamples PrepareVrSamples(const VrRecordingInput& input, const VrPrepareOptions& options = {},
                                  PrepareSummary* summary = nullptr);

}  // namespace handpose::gaze
