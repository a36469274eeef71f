// Writers for the device formats that lib/io reads but does not write: Pupil Player
// gaze_positions.csv and info.player.json, NumPy .npy (world_timestamps), leapjs-playback
// JSON, grasp annotation and object-box CSVs (docs/gaze-formats.md), and an MJPG .avi
// writer (libjpeg frames in an AVI 1.0 container) with an OpenCV reader. Files are written atomically.
#pragma once

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "handpose/io/annotations.hpp"
#include "handpose/eyetracking/gaze.hpp"
#include "handpose/mocap/leap.hpp"

namespace handpose::synth {

// One Pupil gaze row. position_norm is CANONICAL (top-left origin, y down); the writer
// stores Pupil's bottom-left norm_pos. 3-D fields in the scene camera frame, mm.
struct PupilGazeRow {
  double time_s = 0;
  std::int64_t world_index = 0;
  double confidence = 0;
  Eigen::Vector2d position_norm = Eigen::Vector2d::Zero();
  Eigen::Vector3d point_3d_mm = Eigen::Vector3d::Zero();
  Eigen::Vector3d eye_center0_mm = Eigen::Vector3d::Zero(), eye_center1_mm = Eigen::Vector3d::Zero();
  Eigen::Vector3d normal0 = Eigen::Vector3d::UnitZ(), normal1 = Eigen::Vector3d::UnitZ();
};
void WritePupilGazeCsv(const std::filesystem::path& path, const std::vector<PupilGazeRow>& rows);
void WritePupilInfo(const std::filesystem::path& path, const io::PupilRecordingInfo& info);

// 1-D little-endian float64 .npy (version 1.0).
void WriteNpyF8(const std::filesystem::path& path, const std::vector<double>& values);

// leapjs-playback document {name, frames: [...]} with SDK v2 hands and pointables.
struct LeapWriteFinger {
  io::FingerType type = io::FingerType::kIndex;
  Eigen::Vector3d tip_mm, dip_mm, pip_mm, mcp_mm, direction;
};
struct LeapWriteHand {
  std::int64_t id = 1;
  io::HandSide side = io::HandSide::kRight;
  Eigen::Vector3d palm_mm, palm_normal, direction;
  std::vector<LeapWriteFinger> fingers;
};
struct LeapWriteFrame {
  std::int64_t id = 0;
  double time_s = 0;  // written as integer microseconds
  std::optional<LeapWriteHand> hand;  // nullopt: no hand tracked in this frame
};
void WriteLeapPlayback(const std::filesystem::path& path, const std::string& name,
                       const std::vector<LeapWriteFrame>& frames);

// `trial,grasp,begin_frame,touch_frame,end_frame[,extra...]` (frame indices); `extra`
// columns (e.g. object, index, reject) are appended after the five the reader needs.
struct AnnotationRow {
  std::string trial, grasp;
  std::int64_t begin_frame = 0, touch_frame = 0, end_frame = 0;
  std::vector<std::string> extra;
};
void WriteGraspAnnotationsCsv(const std::filesystem::path& path, const std::vector<AnnotationRow>& rows,
                              const std::vector<std::string>& extra_columns = {});

// `frame,x,y,w,h,object` (pixels, upper-left corner).
void WriteObjectBoxesCsv(const std::filesystem::path& path, const std::vector<io::ObjectBox>& boxes);

// MJPG .avi: each frame a JPEG (cv::imencode), AVI 1.0 with an idx1 index; no FFmpeg.
class MjpgWriter {
 public:
  // Writes to a temporary sibling; Close() renames it into place. IoError when it cannot open.
  MjpgWriter(const std::filesystem::path& path, double fps, int width, int height, int quality = 85);
  ~MjpgWriter();
  MjpgWriter(const MjpgWriter&) = delete;
  MjpgWriter& operator=(const MjpgWriter&) = delete;
  void WriteBgr(const std::uint8_t* bgr);  // H x W x 3, BGR order (OpenCV's)
  void Close();
  std::int64_t frames() const { return frames_; }

 private:
  struct Impl;
  Impl* impl_;
  std::int64_t frames_ = 0;
};

struct VideoInfo {
  std::int64_t frames = 0;  // frames actually decodable
  double fps = 0;
  int width = 0, height = 0;
};
// Decodes every frame with cv::VideoCapture (OpenCV's MJPEG reader); InputError naming the
// file when it cannot be opened.
VideoInfo ProbeVideo(const std::filesystem::path& path);
// Frame `index` as RGB bytes (H x W x 3); InputError when absent.
std::vector<std::uint8_t> ReadVideoFrameRgb(const std::filesystem::path& path, std::int64_t index,
                                            int* width = nullptr, int* height = nullptr);

}  // namespace handpose::synth
