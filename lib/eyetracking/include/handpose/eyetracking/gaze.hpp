// Eye-tracker recordings (Pupil Labs Core, SMI BeGaze text, Tobii Pro Glasses 2,
// generic CSV) read into one canonical form: gaze in the scene-camera image,
// normalised 0..1 with origin at the TOP-LEFT corner, x right, y down; times in
// seconds in the device's own clock. See docs/gaze-formats.md for each format.
#pragma once

#include <Eigen/Core>

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <limits>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace handpose::io {

enum class GazeFormat { kPupilCsv, kSmiText, kTobiiLivedata, kGenericCsv };
std::string_view ToString(GazeFormat format);

struct FrameSize {
  int width_px = 0;
  int height_px = 0;
};

// Which eye(s) a sample was computed from.
enum class GazeEye { kBinocular, kLeft, kRight, kUnknown };

struct GazeSample {
  double time_s = 0;                 // device clock (GazeRecording::clock)
  // Scene image, top-left origin, y down; 0..1 inside the frame (may lie
  // outside when the device reports gaze beyond the camera's field of view).
  // NaN when the device wrote no position.
  Eigen::Vector2d position_norm{Eigen::Vector2d::Constant(std::numeric_limits<double>::quiet_NaN())};
  double confidence = 0;             // 0..1; formats without one use 1 (valid) / 0 (invalid)
  bool valid = false;                // the device's own validity flag and a finite position
  GazeEye eye = GazeEye::kUnknown;
  std::int64_t frame_index = -1;     // device's scene-frame / sample index (Pupil world_index, Tobii gidx)
  // 3-D gaze point in the scene camera's frame (mm): Pupil gaze_point_3d, Tobii gp3.
  std::optional<Eigen::Vector3d> point_3d_mm;
  // Unit gaze direction in the scene camera's frame: mean of the available
  // per-eye vectors (Pupil gaze_normal0/1, Tobii gd), renormalised.
  std::optional<Eigen::Vector3d> direction;
};

struct GazeClock {
  std::string name;                  // "pupil", "smi", "tobii", or the generic CSV's column
  std::string origin;                // what time 0 means, in words
  // Seconds to add to time_s to get Unix time, when the metadata gives it
  // (Pupil info.player.json: start_time_system_s - start_time_synced_s).
  std::optional<double> unix_offset_s;
};

// One (device time, scene-video time) pair: Tobii "vts" sync packets.
struct VideoSyncPoint {
  double time_s = 0;
  double video_time_s = 0;
};

struct GazeRecording {
  GazeFormat format = GazeFormat::kGenericCsv;
  std::filesystem::path source;
  GazeClock clock;
  std::optional<FrameSize> frame_size;  // scene camera, when known (pixels <-> normalised)
  double nominal_rate_hz = 0;           // metadata or detected from the median interval
  std::vector<GazeSample> samples;      // in time order
  std::vector<VideoSyncPoint> video_sync;
  // One line per change the reader made or anomaly it accepted (rows dropped,
  // samples outside the frame, metadata mismatches); empty for a clean file.
  std::vector<std::string> repair_log;

  std::size_t num_valid() const;
  double duration_s() const;  // last - first sample time; 0 when fewer than 2
};

// Pixels (top-left origin, y down) <-> canonical normalised coordinates.
Eigen::Vector2d NormToPixels(const Eigen::Vector2d& position_norm, const FrameSize& frame);
Eigen::Vector2d PixelsToNorm(const Eigen::Vector2d& position_px, const FrameSize& frame);

// Scene-video time of a device time using the latest sync point at or before
// it (the first one for earlier times); identity when there is none.
double VideoTimeFromDeviceTime(const GazeRecording& recording, double time_s);
double DeviceTimeFromVideoTime(const GazeRecording& recording, double video_time_s);

// What to do with a valid sample whose position lies outside [0,1]^2.
enum class OutOfFramePolicy {
  kKeep,        // keep as is (counted in the repair log); default
  kClamp,       // clamp into [0,1] (counted)
  kInvalidate,  // mark invalid (counted)
  kError,       // throw InputError naming the row
};

// Column mapping for a generic gaze CSV, usually from a TOML table:
//   delimiter = ","             time_column = "t"      time_unit = "s|ms|us|ns"
//   x_column = "x"              y_column = "y"         position_unit = "px|normalized"
//   y_up = false                confidence_column = "conf"   (optional)
//   valid_column = "ok"         (optional, nonzero = valid)
//   frame_width_px = 1280       frame_height_px = 960  (required for px)
struct GazeCsvMapping {
  char delimiter = ',';
  std::string time_column;
  double time_scale_to_s = 1.0;  // from time_unit
  std::string x_column;
  std::string y_column;
  bool position_in_pixels = false;
  bool y_up = false;
  std::string confidence_column;  // empty: every finite row has confidence 1
  std::string valid_column;
  std::optional<FrameSize> frame_size;
};
// Parses the TOML table text above (keys at top level or under [gaze_csv]);
// ConfigError naming `source` and the key on any unknown key or bad value.
GazeCsvMapping ParseGazeCsvMapping(std::string_view toml_text, const std::string& source);

struct GazeReadOptions {
  std::optional<GazeFormat> format;          // else detected from the path and contents
  std::optional<FrameSize> frame_size;       // overrides/provides the scene-camera size
  OutOfFramePolicy out_of_frame = OutOfFramePolicy::kKeep;
  // Timestamps going backwards are an InputError naming the row unless this
  // is set; then samples are stably sorted and the repair is logged.
  bool sort_unordered = false;
  std::optional<GazeCsvMapping> csv_mapping;  // required for kGenericCsv
  // Folder holding metadata (Pupil info.player.json; Tobii recording.json,
  // segment.json, sysinfo.json); empty: the data file's folder and up to two
  // folders above it are searched.
  std::filesystem::path metadata_dir;
  // SMI: which eye's POR columns to use when both exist (kBinocular = mean of the two).
  GazeEye smi_eye = GazeEye::kBinocular;
};

// Dispatch. `path` may be: a Pupil gaze_positions.csv or an export folder
// holding one; a Tobii livedata.json[.gz] or a recording/segment folder
// holding segments/1/livedata.json.gz; an SMI .txt; a CSV with
// options.csv_mapping; or a .toml descriptor naming `file` (relative to the
// descriptor), `format` ("pupil", "smi", "tobii", "csv"), optional
// frame_width_px/frame_height_px, and for "csv" the mapping keys above.
// Every reader throws InputError naming the file and row on malformed data, and
// when no sample is valid at all (an all-zero-confidence recording is useless
// downstream, so it is refused rather than returned empty).
GazeRecording ReadGaze(const std::filesystem::path& path, const GazeReadOptions& options = {});

GazeRecording ReadPupilGazeCsv(const std::filesystem::path& path, const GazeReadOptions& options = {});
GazeRecording ReadSmiText(const std::filesystem::path& path, const GazeReadOptions& options = {});
GazeRecording ReadTobiiLivedata(const std::filesystem::path& path, const GazeReadOptions& options = {});
GazeRecording ReadGazeCsv(const std::filesystem::path& path, const GazeCsvMapping& mapping,
                          const GazeReadOptions& options = {});

// Pupil info.player.json (or the older info.csv is NOT supported).
struct PupilRecordingInfo {
  double start_time_synced_s = 0;  // Pupil clock at recording start
  double start_time_system_s = 0;  // Unix time at recording start
  double duration_s = 0;
  std::string software_version;
  std::string recording_uuid;
};
PupilRecordingInfo ReadPupilInfo(const std::filesystem::path& info_player_json);

// Pupil *_timestamps.npy: a 1-D float array in the Pupil clock. Not required
// to be sorted (gaze_timestamps.npy of binocular recordings is not).
std::vector<double> ReadPupilTimestamps(const std::filesystem::path& npy_path);

// Pupil Player fixation / blink exports (same clock as gaze_positions.csv).
struct PupilFixation {
  std::int64_t id = 0;
  double start_s = 0;
  double duration_s = 0;           // the CSV stores milliseconds
  std::int64_t start_frame = 0, end_frame = 0;
  Eigen::Vector2d position_norm;   // canonical (top-left, y down)
  double dispersion_deg = 0;
  double confidence = 0;
};
struct PupilBlink {
  std::int64_t id = 0;
  double start_s = 0, end_s = 0, duration_s = 0;  // the CSV stores seconds
  std::int64_t start_frame = 0, end_frame = 0;
  double confidence = 0;
};
std::vector<PupilFixation> ReadPupilFixations(const std::filesystem::path& path);
std::vector<PupilBlink> ReadPupilBlinks(const std::filesystem::path& path);

}  // namespace handpose::io
