// In-memory optical motion-capture recording shared by the C3D, Vicon Nexus CSV
// and Qualisys TSV readers/writers. Positions are in the capture system's lab
// frame, always in millimetres; an invisible sample is NaN AND visible == false.
// Model outputs (joint angles etc.) keep the units the file declares.
#pragma once

#include <Eigen/Core>

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace handpose::io {

// Counts of everything a reader defaulted, repaired or dropped, keyed by the
// names listed in docs/mocap-formats.md (e.g. "c3d.zero_position_missing").
class RepairLog {
 public:
  void Add(std::string_view key, std::int64_t count = 1);
  std::int64_t Count(std::string_view key) const;  // 0 when never added
  const std::vector<std::pair<std::string, std::int64_t>>& entries() const { return entries_; }
  bool empty() const { return entries_.empty(); }
  std::string Summary() const;  // "key=count, key=count"

 private:
  std::vector<std::pair<std::string, std::int64_t>> entries_;
};

// A named model output, e.g. "LAnkleAngles" with components X/Y/Z in deg, or a
// Vicon segment with RX..SZ. Missing values are NaN.
struct MocapChannel {
  std::string name;                     // subject prefix removed
  std::vector<std::string> components;  // "X","Y","Z" or "RX",...
  std::vector<std::string> units;       // one per component, as the file writes it
  Eigen::MatrixXd values;               // frames x components
};

struct MocapMetadata {
  std::string source_format;       // "c3d", "vicon-csv", "qualisys-tsv", "" when built in memory
  std::string subject;             // subject prefix stripped from labels ("" if none)
  std::string manufacturer;        // C3D MANUFACTURER:COMPANY
  std::string software;            // C3D MANUFACTURER:SOFTWARE
  std::string software_version;    // C3D MANUFACTURER:VERSION_LABEL / SOFTWARE_VERSION
  std::string source_point_units;  // the file's length unit before conversion ("mm", "m", ...)
  int analog_channels = 0;         // C3D analog channels present (skipped, not decoded)
  double analog_rate_hz = 0.0;
};

struct MocapRecording {
  double rate_hz = 0.0;
  std::int64_t first_frame = 1;             // file frame number of row 0
  std::vector<std::string> marker_labels;   // subject prefix removed
  std::vector<Eigen::Matrix3Xd> positions_mm;  // [frame] 3 x markers; NaN where invisible
  Eigen::Array<bool, Eigen::Dynamic, Eigen::Dynamic> visible;  // frames x markers
  Eigen::MatrixXd residual_mm;  // frames x markers; NaN where invisible or not recorded
  std::vector<MocapChannel> model_outputs;
  MocapMetadata metadata;
  RepairLog repairs;

  int num_frames() const { return static_cast<int>(positions_mm.size()); }
  int num_markers() const { return static_cast<int>(marker_labels.size()); }
  // Exact label match; nullopt when absent.
  std::optional<int> MarkerIndex(std::string_view label) const;
  const MocapChannel* FindOutput(std::string_view name) const;
  // Sizes all match, visible <=> all three coordinates finite, channel shapes.
  // Throws InputError naming `context` and the first violation.
  void CheckInvariants(const std::string& context) const;
};

// Allocates `frames` x `markers` storage, every sample invisible (NaN).
MocapRecording MakeEmptyRecording(int frames, std::vector<std::string> labels, double rate_hz);

// Reads .c3d, Vicon Nexus .csv or Qualisys .tsv, chosen by extension and, when
// the extension is unknown, by content (C3D key byte 0x50, "NO_OF_FRAMES").
MocapRecording ReadMocap(const std::filesystem::path& path);

}  // namespace handpose::io
