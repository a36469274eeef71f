// Pupil Player exports. norm_pos in Pupil has its origin at the BOTTOM-left
// with y up; the canonical form flips y (y_canonical = 1 - norm_pos_y).
#include <fmt/format.h>

#include <cmath>
#include <nlohmann/json.hpp>

#include "gaze_internal.hpp"
#include "handpose/core/text_fields.hpp"
#include "handpose/core/atomic_file.hpp"
#include "handpose/core/error.hpp"
#include "handpose/eyetracking/gaze.hpp"
#include "handpose/io/npy.hpp"
#include "handpose/core/input_limits.hpp"

namespace handpose::io {

namespace fs = std::filesystem;
using text::ColumnIndex;
using text::LineLabel;
using text::ParseDouble;
using text::ParseInt;

namespace {

// A CSV file with a header row, read field by field with row-naming errors.
struct PupilTable {
  std::string file;
  ColumnIndex columns;
  std::vector<std::string> lines;

  static PupilTable Load(const fs::path& path) {
    PupilTable t;
    t.file = path.string();
    t.lines = text::ReadLines(path);
    if (t.lines.empty() || text::TrimView(t.lines[0]).empty()) {
      throw InputError::At(t.file, "line 1", "a header row", "an empty file");
    }
    t.columns = ColumnIndex(text::SplitFields(t.lines[0], ','));
    return t;
  }

  std::size_t Require(std::initializer_list<std::string_view> names) const {
    if (auto i = columns.FindAny(names)) return *i;
    throw InputError::At(file, "line 1 (header)", fmt::format("a column '{}'", *names.begin()),
                         fmt::format("columns [{}]", columns.Joined()));
  }

  std::vector<std::string> Row(std::size_t line) const {
    auto fields = text::SplitFields(lines[line], ',');
    if (fields.size() != columns.names().size()) {
      throw InputError::At(file, LineLabel(line), fmt::format("{} fields as in the header", columns.names().size()),
                           fmt::format("{} fields", fields.size()));
    }
    return fields;
  }

  double Number(const std::vector<std::string>& row, std::size_t col, std::size_t line) const {
    const auto v = ParseDouble(row[col]);
    if (!v || !std::isfinite(*v)) {
      throw InputError::At(file, LineLabel(line), fmt::format("a finite number in column {}", input::Quote(columns.names()[col])),
                           input::Quote(row[col]));
    }
    return *v;
  }

  std::int64_t Integer(const std::vector<std::string>& row, std::size_t col, std::size_t line) const {
    const auto v = ParseInt(row[col]);
    if (!v) {
      throw InputError::At(file, LineLabel(line), fmt::format("an integer in column {}", input::Quote(columns.names()[col])),
                           input::Quote(row[col]));
    }
    return *v;
  }

  // nullopt when every one of the three cells is empty; error when only some are.
  std::optional<Eigen::Vector3d> Vec3(const std::vector<std::string>& row, const std::string& prefix,
                                      std::size_t line) const {
    const auto cx = columns.Find(prefix + "x");
    const auto cy = columns.Find(prefix + "y");
    const auto cz = columns.Find(prefix + "z");
    if (!cx || !cy || !cz) return std::nullopt;
    const bool ex = text::TrimView(row[*cx]).empty();
    const bool ey = text::TrimView(row[*cy]).empty();
    const bool ez = text::TrimView(row[*cz]).empty();
    if (ex && ey && ez) return std::nullopt;
    return Eigen::Vector3d(Number(row, *cx, line), Number(row, *cy, line), Number(row, *cz, line));
  }
};

bool IsBlank(const std::string& line) { return text::TrimView(line).empty(); }

}  // namespace

GazeRecording ReadPupilGazeCsv(const fs::path& path, const GazeReadOptions& options) {
  const PupilTable t = PupilTable::Load(path);
  const std::size_t c_time = t.Require({"gaze_timestamp", "timestamp"});
  const std::size_t c_conf = t.Require({"confidence"});
  const std::size_t c_x = t.Require({"norm_pos_x"});
  const std::size_t c_y = t.Require({"norm_pos_y"});
  const auto c_index = t.columns.FindAny({"world_index", "index"});
  const auto c_base = t.columns.Find("base_data");

  GazeRecording rec;
  rec.format = GazeFormat::kPupilCsv;
  rec.source = path;
  rec.clock.name = "pupil";
  rec.clock.origin = "Pupil Capture clock (s; epoch set by Capture, see info.player.json)";
  rec.frame_size = options.frame_size;
  std::vector<std::string> labels;

  for (std::size_t line = 1; line < t.lines.size(); ++line) {
    if (IsBlank(t.lines[line])) continue;
    const auto row = t.Row(line);
    GazeSample g;
    g.time_s = t.Number(row, c_time, line);
    g.confidence = t.Number(row, c_conf, line);
    if (g.confidence < 0 || g.confidence > 1) {
      throw InputError::At(t.file, LineLabel(line), "a confidence in [0, 1]", row[c_conf]);
    }
    const double x = t.Number(row, c_x, line);
    const double y = t.Number(row, c_y, line);
    g.position_norm = Eigen::Vector2d(x, 1.0 - y);
    if (c_index) g.frame_index = t.Integer(row, *c_index, line);
    g.point_3d_mm = t.Vec3(row, "gaze_point_3d_", line);
    const auto n0 = t.Vec3(row, "gaze_normal0_", line);
    const auto n1 = t.Vec3(row, "gaze_normal1_", line);
    if (n0 || n1) {
      Eigen::Vector3d d = Eigen::Vector3d::Zero();
      if (n0) d += n0->normalized();
      if (n1) d += n1->normalized();
      if (d.norm() > 0) g.direction = d.normalized();
    }
    // Eye: base_data lists "timestamp-eyeid" pairs; eye0 is the right-eye camera.
    bool eye0 = n0.has_value(), eye1 = n1.has_value();
    if (c_base) {
      eye0 = eye1 = false;
      for (const auto& tok : text::SplitFields(row[*c_base], ' ')) {
        if (tok.size() >= 2 && tok[tok.size() - 2] == '-') {
          if (tok.back() == '0') eye0 = true;
          if (tok.back() == '1') eye1 = true;
        }
      }
    }
    g.eye = eye0 && eye1 ? GazeEye::kBinocular : eye0 ? GazeEye::kRight : eye1 ? GazeEye::kLeft : GazeEye::kUnknown;
    g.valid = g.confidence > 0;
    rec.samples.push_back(std::move(g));
    labels.push_back(LineLabel(line));
  }

  const fs::path info = options.metadata_dir.empty()
                            ? gaze_detail::FindMetadata(path.parent_path(), "info.player.json")
                            : gaze_detail::FindMetadata(options.metadata_dir, "info.player.json");
  if (!info.empty()) {
    const PupilRecordingInfo pi = ReadPupilInfo(info);
    rec.clock.unix_offset_s = pi.start_time_system_s - pi.start_time_synced_s;
    rec.clock.origin = fmt::format("Pupil Capture clock; {:.6f} s = Unix {:.6f} (from {})", pi.start_time_synced_s,
                                   pi.start_time_system_s, info.string());
  }
  gaze_detail::Finalise(rec, std::move(labels), options);
  return rec;
}

PupilRecordingInfo ReadPupilInfo(const fs::path& path) {
  const std::string file = path.string();
  nlohmann::json j = input::ParseJson(ReadFile(path), file, "", "valid JSON");
  const auto number = [&](const char* key, bool required) -> double {
    if (!j.contains(key)) {
      if (required) throw InputError::At(file, key, "a number", "no such key");
      return 0;
    }
    if (!j[key].is_number()) throw InputError::At(file, key, "a number", input::QuoteJson(j[key]));
    return j[key].get<double>();
  };
  PupilRecordingInfo info;
  info.start_time_synced_s = number("start_time_synced_s", true);
  info.start_time_system_s = number("start_time_system_s", true);
  info.duration_s = number("duration_s", false);
  if (j.contains("recording_software_version") && j["recording_software_version"].is_string()) {
    info.software_version = j["recording_software_version"].get<std::string>();
  }
  if (j.contains("recording_uuid") && j["recording_uuid"].is_string()) {
    info.recording_uuid = j["recording_uuid"].get<std::string>();
  }
  return info;
}

std::vector<double> ReadPupilTimestamps(const fs::path& path) {
  NpyArray a = ReadNpy(path);
  if (a.shape.size() != 1) {
    throw InputError::At(path.string(), "header 'shape'", "a 1-D array of timestamps",
                         fmt::format("{} dimensions", a.shape.size()));
  }
  if (a.descr.size() < 2 || a.descr[1] != 'f') {
    throw InputError::At(path.string(), "header 'descr'", "a float dtype (<f8 or <f4)", a.descr);
  }
  for (std::size_t i = 0; i < a.values.size(); ++i) {
    if (!std::isfinite(a.values[i])) {
      throw InputError::At(path.string(), fmt::format("element {}", i), "a finite timestamp", "NaN or inf");
    }
  }
  return std::move(a.values);
}

std::vector<PupilFixation> ReadPupilFixations(const fs::path& path) {
  const PupilTable t = PupilTable::Load(path);
  const auto c_id = t.Require({"id"});
  const auto c_start = t.Require({"start_timestamp"});
  const auto c_dur = t.Require({"duration"});
  const auto c_sf = t.Require({"start_frame_index"});
  const auto c_ef = t.Require({"end_frame_index"});
  const auto c_x = t.Require({"norm_pos_x"});
  const auto c_y = t.Require({"norm_pos_y"});
  const auto c_disp = t.Require({"dispersion"});
  const auto c_conf = t.Require({"confidence"});
  std::vector<PupilFixation> out;
  for (std::size_t line = 1; line < t.lines.size(); ++line) {
    if (IsBlank(t.lines[line])) continue;
    const auto row = t.Row(line);
    PupilFixation f;
    f.id = t.Integer(row, c_id, line);
    f.start_s = t.Number(row, c_start, line);
    f.duration_s = t.Number(row, c_dur, line) * 1e-3;
    f.start_frame = t.Integer(row, c_sf, line);
    f.end_frame = t.Integer(row, c_ef, line);
    f.position_norm = Eigen::Vector2d(t.Number(row, c_x, line), 1.0 - t.Number(row, c_y, line));
    f.dispersion_deg = t.Number(row, c_disp, line);
    f.confidence = t.Number(row, c_conf, line);
    if (f.duration_s < 0 || f.end_frame < f.start_frame) {
      throw InputError::At(t.file, LineLabel(line), "a non-negative duration and end_frame >= start_frame",
                           fmt::format("duration {} ms, frames {}..{}", row[c_dur], f.start_frame, f.end_frame));
    }
    out.push_back(f);
  }
  return out;
}

std::vector<PupilBlink> ReadPupilBlinks(const fs::path& path) {
  const PupilTable t = PupilTable::Load(path);
  const auto c_id = t.Require({"id"});
  const auto c_start = t.Require({"start_timestamp"});
  const auto c_end = t.Require({"end_timestamp"});
  const auto c_dur = t.Require({"duration"});
  const auto c_sf = t.Require({"start_frame_index"});
  const auto c_ef = t.Require({"end_frame_index"});
  const auto c_conf = t.Require({"confidence"});
  std::vector<PupilBlink> out;
  for (std::size_t line = 1; line < t.lines.size(); ++line) {
    if (IsBlank(t.lines[line])) continue;
    const auto row = t.Row(line);
    PupilBlink b;
    b.id = t.Integer(row, c_id, line);
    b.start_s = t.Number(row, c_start, line);
    b.end_s = t.Number(row, c_end, line);
    b.duration_s = t.Number(row, c_dur, line);
    b.start_frame = t.Integer(row, c_sf, line);
    b.end_frame = t.Integer(row, c_ef, line);
    b.confidence = t.Number(row, c_conf, line);
    if (b.end_s < b.start_s || std::abs((b.end_s - b.start_s) - b.duration_s) > 1e-3) {
      throw InputError::At(t.file, LineLabel(line), "end_timestamp >= start_timestamp and duration = end - start (s)",
                           fmt::format("start {}, end {}, duration {}", row[c_start], row[c_end], row[c_dur]));
    }
    out.push_back(b);
  }
  return out;
}

}  // namespace handpose::io
