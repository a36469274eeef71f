// The session descriptor (`session.toml`, docs/session-descriptor.md): which mocap
// and touch files make up one recording session, the tablet's geometry, and the
// options of the clock synchronisation. Paths are resolved against the
// descriptor's folder; lengths in mm as the descriptor writes them.
#pragma once

#include <array>
#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "handpose/touch/touch_log.hpp"

namespace handpose::sync {

enum class PoseSource { kAuto, kModelOutputs, kMarkers };

struct TabletPoseSpec {
  // Either three screen-corner marker labels (top-left, top-right, bottom-left) ...
  std::vector<std::string> corner_markers;
  // ... or an explicit mocap_from_tablet transform.
  std::optional<std::array<double, 3>> rotation_zyx_deg;
  std::optional<std::array<double, 3>> translation_mm;
};

struct SyncSettings {
  double max_offset_s = 30.0;
  double contact_height_mm = 6.0;
  double min_overlap_s = 10.0;
  bool fit_drift = true;
  // Without a trial table: a pause of at least this long with no touch contact starts
  // a new trial (docs/session-descriptor.md).
  double trial_gap_s = 0.5;
};

// One row of the descriptor's [[trials]] table: a named span of the mocap clock
// (seconds from the recording's first frame), begin inclusive, end exclusive.
struct TrialSpec {
  std::string name;
  double begin_s = 0.0, end_s = 0.0;
};

struct SessionDescriptor {
  std::filesystem::path descriptor_path;  // the session.toml itself
  std::string text;                       // its TOML text (for provenance)
  std::string name, subject, hand = "right";
  std::filesystem::path mocap_file;       // absolute or relative to the cwd
  std::string hand_model;                 // as written
  std::filesystem::path hand_model_path;  // resolved skeleton TOML
  std::string marker_prefix;
  PoseSource pose_source = PoseSource::kAuto;
  std::map<std::string, std::string> marker_map;  // file label -> skeleton marker site
  std::filesystem::path touch_file;
  std::optional<io::TouchUnits> touch_units;  // CSV only
  io::DeviceGeometry device;
  std::optional<TabletPoseSpec> tablet;
  SyncSettings sync;
  std::vector<TrialSpec> trials;  // sorted by begin_s, non-overlapping; empty: segment by contact gaps
};

// `path` is a session folder or its session.toml. Throws IoError when it cannot be
// read, ConfigError naming the file and key for an unknown key, a wrong type or
// value, and InputError naming the files the descriptor lists that do not exist.
SessionDescriptor ReadSessionDescriptor(const std::filesystem::path& path);

// Resolves a hand-model name from a descriptor: an existing path (relative to
// `base_dir` first), else configs/hand/<name>.toml of this build.
std::filesystem::path ResolveHandModel(const std::string& name, const std::filesystem::path& base_dir);

}  // namespace handpose::sync
