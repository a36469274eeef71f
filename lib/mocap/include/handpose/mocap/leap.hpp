// Leap Motion frame recordings: the leapjs-playback JSON ({name, frames:[...]},
// SDK v2 skeletal data) and the 2012 LeapWebVisualizer line-delimited JSON.
// Positions in mm and directions as unit vectors, both in the Leap device frame
// (origin at the controller, y up, z toward the user); times in seconds.
#pragma once

#include <Eigen/Core>

#include <array>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace handpose::io {

enum class LeapFormat { kPlayback, kWebVisualizer };

enum class FingerType { kThumb = 0, kIndex = 1, kMiddle = 2, kRing = 3, kPinky = 4, kUnknown = 5 };

struct LeapFinger {
  std::int64_t id = 0;
  FingerType type = FingerType::kUnknown;  // the old format does not label fingers
  Eigen::Vector3d tip_mm = Eigen::Vector3d::Zero();
  std::optional<Eigen::Vector3d> dip_mm, pip_mm, mcp_mm;  // SDK v2 only
  std::optional<Eigen::Vector3d> direction;
};

enum class HandSide { kLeft, kRight, kUnknown };

struct LeapHand {
  std::int64_t id = 0;
  HandSide side = HandSide::kUnknown;
  std::optional<Eigen::Vector3d> palm_mm;      // palm centre; null in some old-format frames
  std::optional<Eigen::Vector3d> palm_normal;  // unit, pointing out of the palm
  std::optional<Eigen::Vector3d> direction;    // unit, palm toward the fingers
  // Wrist: the file's value when present, else derived (wrist_derived = true)
  // as palm - ((mcp_middle - palm) . direction) * direction, i.e. the palm
  // centre taken as midway between wrist and middle knuckle along the hand
  // direction. Empty when neither is possible (no middle MCP, old format).
  std::optional<Eigen::Vector3d> wrist_mm;
  bool wrist_derived = false;
  std::vector<LeapFinger> fingers;

  const LeapFinger* Finger(FingerType type) const;  // nullptr when absent
};

struct LeapFrame {
  std::int64_t id = 0;
  double time_s = 0;  // Leap clock (µs timestamps converted to s)
  std::vector<LeapHand> hands;
  std::size_t line = 0;  // 1-based source line (line-delimited format) or frame index + 1

  // No hand with a palm position: unusable for the 24-D vector.
  bool missing() const;
};

struct LeapRecording {
  LeapFormat format = LeapFormat::kPlayback;
  std::filesystem::path source;
  std::string name;                  // playback "name"
  std::vector<LeapFrame> frames;     // every frame in the file, in time order
  std::size_t frames_without_hand = 0;
  std::size_t frames_without_palm = 0;  // has hands, but none with a palm position
  std::size_t non_frame_lines = 0;      // state lines ("initialized", "connected")
  std::vector<std::string> repair_log;

  std::size_t num_missing() const { return frames_without_hand + frames_without_palm; }
  double duration_s() const;
};

// Detects the format from the contents. InputError naming file and line/frame
// for bad JSON, missing timestamps, malformed vectors or timestamps going
// backwards; the compact leapjs "packed" layout is refused with a clear error.
LeapRecording ReadLeapRecording(const std::filesystem::path& path);

// Thesis §7.2 hand vector: wrist(3), palm(3), palm + normal_offset_mm * unit
// normal(3), fingertips thumb..pinky(15), all mm. The thesis says "offset by a
// unit vector" without a unit; 1 mm is the literal reading in Leap units (a
// Unity scene in metres would make it 1000 mm), hence the option.
struct Leap24DOptions {
  HandSide prefer = HandSide::kRight;  // the hand of that side; if no hand is
                                       // labelled, the first hand with a palm
  double normal_offset_mm = 1.0;
};
using LeapHandVector = std::array<double, 24>;
// nullopt when the chosen hand is absent or lacks a palm, normal, wrist or any
// of the five typed fingertips (so old-format frames always give nullopt).
std::optional<LeapHandVector> Leap24DVector(const LeapFrame& frame, const Leap24DOptions& options = {});

}  // namespace handpose::io
