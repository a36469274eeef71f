#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <limits>
#include <numeric>

#include <toml++/toml.h>

#include "gaze_internal.hpp"
#include "handpose/core/input_limits.hpp"
#include "handpose/core/config_keys.hpp"
#include "handpose/core/text_fields.hpp"
#include "handpose/core/atomic_file.hpp"
#include "handpose/core/error.hpp"
#include "handpose/core/logging.hpp"
#include "handpose/eyetracking/gaze.hpp"

namespace handpose::io {

namespace fs = std::filesystem;

std::string_view ToString(GazeFormat format) {
  switch (format) {
    case GazeFormat::kPupilCsv: return "pupil";
    case GazeFormat::kSmiText: return "smi";
    case GazeFormat::kTobiiLivedata: return "tobii";
    case GazeFormat::kGenericCsv: return "csv";
  }
  return "unknown";
}

std::size_t GazeRecording::num_valid() const {
  return static_cast<std::size_t>(
      std::count_if(samples.begin(), samples.end(), [](const GazeSample& s) { return s.valid; }));
}

double GazeRecording::duration_s() const {
  return samples.size() < 2 ? 0.0 : samples.back().time_s - samples.front().time_s;
}

Eigen::Vector2d NormToPixels(const Eigen::Vector2d& p, const FrameSize& frame) {
  return {p.x() * frame.width_px, p.y() * frame.height_px};
}

Eigen::Vector2d PixelsToNorm(const Eigen::Vector2d& p, const FrameSize& frame) {
  return {p.x() / frame.width_px, p.y() / frame.height_px};
}

double VideoTimeFromDeviceTime(const GazeRecording& rec, double time_s) {
  const auto& sync = rec.video_sync;
  if (sync.empty()) return time_s;
  auto it = std::upper_bound(sync.begin(), sync.end(), time_s,
                             [](double t, const VideoSyncPoint& p) { return t < p.time_s; });
  const VideoSyncPoint& p = it == sync.begin() ? sync.front() : *(it - 1);
  return p.video_time_s + (time_s - p.time_s);
}

double DeviceTimeFromVideoTime(const GazeRecording& rec, double video_time_s) {
  const auto& sync = rec.video_sync;
  if (sync.empty()) return video_time_s;
  auto it = std::upper_bound(sync.begin(), sync.end(), video_time_s,
                             [](double t, const VideoSyncPoint& p) { return t < p.video_time_s; });
  const VideoSyncPoint& p = it == sync.begin() ? sync.front() : *(it - 1);
  return p.time_s + (video_time_s - p.video_time_s);
}

namespace gaze_detail {

double MedianIntervalS(const std::vector<GazeSample>& samples) {
  std::vector<double> dt;
  dt.reserve(samples.size());
  for (std::size_t i = 1; i < samples.size(); ++i) {
    const double d = samples[i].time_s - samples[i - 1].time_s;
    if (d > 0) dt.push_back(d);
  }
  if (dt.empty()) return 0;
  auto mid = dt.begin() + static_cast<std::ptrdiff_t>(dt.size() / 2);
  std::nth_element(dt.begin(), mid, dt.end());
  return *mid;
}

fs::path FindMetadata(const fs::path& dir, const std::string& leaf) {
  fs::path d = dir.empty() ? fs::path(".") : dir;
  for (int up = 0; up < 3; ++up) {
    std::error_code ec;
    if (fs::is_regular_file(d / leaf, ec)) return d / leaf;
    if (!d.has_parent_path() || d.parent_path() == d) break;
    d = d.parent_path();
  }
  return {};
}

void Finalise(GazeRecording& rec, std::vector<std::string> labels, const GazeReadOptions& options) {
  const std::string file = rec.source.string();
  auto& s = rec.samples;
  if (s.empty()) throw InputError::At(file, "", "at least one gaze sample", "none");

  // Time order.
  for (std::size_t i = 1; i < s.size(); ++i) {
    if (s[i].time_s >= s[i - 1].time_s) continue;
    if (!options.sort_unordered) {
      throw InputError::At(file, labels[i],
                           fmt::format("timestamps that do not go backwards (previous sample at {:.6f} s, {})",
                                       s[i - 1].time_s, labels[i - 1]),
                           fmt::format("{:.6f} s", s[i].time_s));
    }
    const std::string first_backwards = labels[i];
    std::vector<std::size_t> order(s.size());
    std::iota(order.begin(), order.end(), 0);
    std::stable_sort(order.begin(), order.end(),
                     [&](std::size_t a, std::size_t b) { return s[a].time_s < s[b].time_s; });
    std::size_t moved = 0;
    std::vector<GazeSample> sorted;
    std::vector<std::string> sorted_labels;
    sorted.reserve(s.size());
    sorted_labels.reserve(s.size());
    for (std::size_t k = 0; k < order.size(); ++k) {
      if (order[k] != k) ++moved;
      sorted.push_back(std::move(s[order[k]]));
      sorted_labels.push_back(std::move(labels[order[k]]));
    }
    s = std::move(sorted);
    labels = std::move(sorted_labels);
    rec.repair_log.push_back(
        fmt::format("timestamps went backwards (first at {}); sorted, {} samples moved", first_backwards, moved));
    break;
  }

  // Out-of-frame positions.
  std::size_t outside = 0;
  for (std::size_t i = 0; i < s.size(); ++i) {
    auto& g = s[i];
    if (!g.valid) continue;
    const auto& p = g.position_norm;
    if (p.x() >= 0 && p.x() <= 1 && p.y() >= 0 && p.y() <= 1) continue;
    ++outside;
    switch (options.out_of_frame) {
      case OutOfFramePolicy::kKeep: break;
      case OutOfFramePolicy::kClamp: g.position_norm = p.cwiseMax(0.0).cwiseMin(1.0); break;
      case OutOfFramePolicy::kInvalidate: g.valid = false; break;
      case OutOfFramePolicy::kError:
        throw InputError::At(file, labels[i], "a gaze position inside the scene frame [0,1]x[0,1]",
                             fmt::format("({:.4f}, {:.4f}) (normalised, top-left origin)", p.x(), p.y()));
    }
  }
  if (outside > 0) {
    const char* what = options.out_of_frame == OutOfFramePolicy::kKeep    ? "kept"
                       : options.out_of_frame == OutOfFramePolicy::kClamp ? "clamped to the frame"
                                                                          : "marked invalid";
    rec.repair_log.push_back(fmt::format("{} valid samples outside the scene frame: {}", outside, what));
  }

  if (rec.num_valid() == 0) {
    throw InputError::At(file, "", "at least one valid gaze sample (confidence > 0, finite position)",
                         fmt::format("none of {} samples", s.size()));
  }
  if (rec.nominal_rate_hz <= 0) {
    const double dt = MedianIntervalS(s);
    rec.nominal_rate_hz = dt > 0 ? 1.0 / dt : 0.0;
  }
  for (const auto& line : rec.repair_log) LogDebug("{}: {}", file, line);
}

}  // namespace gaze_detail

// ---------------------------------------------------------------------------
// Generic CSV mapping and dispatch.

namespace {

double TimeScale(const std::string& unit, const std::string& source) {
  if (unit == "s") return 1.0;
  if (unit == "ms") return 1e-3;
  if (unit == "us") return 1e-6;
  if (unit == "ns") return 1e-9;
  throw ConfigError(fmt::format("{}: time_unit: expected s, ms, us or ns, got {}", source, input::Quote(unit)));
}

GazeCsvMapping MappingFromTable(const toml::table& t, const std::string& source,
                                const std::vector<std::string>& extra_allowed) {
  static const std::vector<std::string> kKeys = {
      "delimiter", "time_column", "time_unit", "x_column", "y_column", "position_unit", "y_up",
      "confidence_column", "valid_column", "frame_width_px", "frame_height_px"};
  std::vector<std::string> known = kKeys;
  known.insert(known.end(), extra_allowed.begin(), extra_allowed.end());
  RejectUnknownKeys(t, known, source);
  const auto str = [&](const char* key, bool required) -> std::string {
    const auto node = t[key];
    if (!node) {
      if (required) throw ConfigError(fmt::format("{}: {}: required key missing", source, key));
      return {};
    }
    const auto v = node.value<std::string>();
    if (!v) throw ConfigError(fmt::format("{}: {}: expected a string", source, key));
    return *v;
  };
  GazeCsvMapping m;
  const std::string delim = str("delimiter", false);
  if (!delim.empty()) {
    if (delim == "\\t" || delim == "tab") m.delimiter = '\t';
    else if (delim.size() == 1) m.delimiter = delim[0];
    else throw ConfigError(fmt::format("{}: delimiter: expected one character or \"tab\", got {}", source, input::Quote(delim)));
  }
  m.time_column = str("time_column", true);
  const std::string unit = str("time_unit", false);
  m.time_scale_to_s = TimeScale(unit.empty() ? "s" : unit, source);
  m.x_column = str("x_column", true);
  m.y_column = str("y_column", true);
  const std::string pos_unit = str("position_unit", true);
  if (pos_unit == "px") m.position_in_pixels = true;
  else if (pos_unit == "normalized" || pos_unit == "normalised") m.position_in_pixels = false;
  else throw ConfigError(fmt::format("{}: position_unit: expected px or normalized, got {}", source, input::Quote(pos_unit)));
  if (const auto node = t["y_up"]) {
    const auto v = node.value<bool>();
    if (!v) throw ConfigError(fmt::format("{}: y_up: expected true or false", source));
    m.y_up = *v;
  }
  m.confidence_column = str("confidence_column", false);
  m.valid_column = str("valid_column", false);
  const auto w = t["frame_width_px"].value<std::int64_t>();
  const auto h = t["frame_height_px"].value<std::int64_t>();
  if (t["frame_width_px"] || t["frame_height_px"]) {
    if (!w || !h || *w <= 0 || *h <= 0 || *w > std::numeric_limits<int>::max() || *h > std::numeric_limits<int>::max()) {
      throw ConfigError(fmt::format("{}: frame_width_px/frame_height_px: expected two positive integers below 2^31", source));
    }
    m.frame_size = FrameSize{static_cast<int>(*w), static_cast<int>(*h)};
  }
  if (m.position_in_pixels && !m.frame_size) {
    throw ConfigError(fmt::format("{}: position_unit = \"px\" needs frame_width_px and frame_height_px", source));
  }
  return m;
}

toml::table ParseToml(std::string_view text, const std::string& source) {
  try {
    return toml::parse(text, source);
  } catch (const toml::parse_error& e) {
    throw ConfigError(fmt::format("{}: {} (line {})", source, e.description(), e.source().begin.line));
  }
}

bool HeaderLooksLikePupil(const fs::path& path) {
  std::ifstream in(path);
  std::string first;
  if (!in || !std::getline(in, first)) throw IoError(fmt::format("{}: cannot read", path.string()));
  return first.find("norm_pos_x") != std::string::npos && first.find("confidence") != std::string::npos;
}

GazeRecording ReadDescriptor(const fs::path& path, const GazeReadOptions& options) {
  const std::string source = path.string();
  const toml::table root = ParseToml(ReadFile(path), source);
  const toml::table* t = root["gaze"].as_table();
  if (!t) t = &root;
  const auto file = (*t)["file"].value<std::string>();
  const auto format = (*t)["format"].value<std::string>();
  if (!file) throw ConfigError(fmt::format("{}: file: required key missing", source));
  if (!format) throw ConfigError(fmt::format("{}: format: required key missing", source));
  GazeReadOptions o = options;
  fs::path data = fs::path(*file);
  if (data.is_relative()) data = path.parent_path() / data;
  if (*format == "csv") {
    o.csv_mapping = MappingFromTable(*t, source, {"file", "format"});
    o.format = GazeFormat::kGenericCsv;
    return ReadGazeCsv(data, *o.csv_mapping, o);
  }
  RejectUnknownKeys(*t, {"file", "format", "frame_width_px", "frame_height_px"},
                    fmt::format("{} (format {})", source, input::Quote(*format)));
  const auto w = (*t)["frame_width_px"].value<std::int64_t>();
  const auto h = (*t)["frame_height_px"].value<std::int64_t>();
  if (w || h) {
    if (!w || !h || *w <= 0 || *h <= 0 || *w > std::numeric_limits<int>::max() || *h > std::numeric_limits<int>::max()) {
      throw ConfigError(fmt::format("{}: frame_width_px/frame_height_px: expected two positive integers below 2^31", source));
    }
    o.frame_size = FrameSize{static_cast<int>(*w), static_cast<int>(*h)};
  }
  if (*format == "pupil") return ReadPupilGazeCsv(data, o);
  if (*format == "smi") return ReadSmiText(data, o);
  if (*format == "tobii") return ReadTobiiLivedata(data, o);
  throw ConfigError(fmt::format("{}: format: expected pupil, smi, tobii or csv, got {}", source, input::Quote(*format)));
}

}  // namespace

GazeCsvMapping ParseGazeCsvMapping(std::string_view toml_text, const std::string& source) {
  const toml::table root = ParseToml(toml_text, source);
  if (const toml::table* t = root["gaze_csv"].as_table()) return MappingFromTable(*t, source, {});
  return MappingFromTable(root, source, {});
}

GazeRecording ReadGaze(const fs::path& path, const GazeReadOptions& options) {
  std::error_code ec;
  if (options.format) {
    switch (*options.format) {
      case GazeFormat::kPupilCsv:
        return ReadPupilGazeCsv(fs::is_directory(path, ec) ? path / "gaze_positions.csv" : path, options);
      case GazeFormat::kSmiText: return ReadSmiText(path, options);
      case GazeFormat::kTobiiLivedata: return ReadTobiiLivedata(path, options);
      case GazeFormat::kGenericCsv:
        if (!options.csv_mapping) {
          throw ConfigError(fmt::format("{}: format csv needs GazeReadOptions::csv_mapping", path.string()));
        }
        return ReadGazeCsv(path, *options.csv_mapping, options);
    }
  }
  if (fs::is_directory(path, ec)) {
    if (fs::is_regular_file(path / "gaze_positions.csv", ec)) return ReadPupilGazeCsv(path / "gaze_positions.csv", options);
    for (const char* leaf : {"livedata.json.gz", "livedata.json", "segments/1/livedata.json.gz"}) {
      if (fs::is_regular_file(path / leaf, ec)) return ReadTobiiLivedata(path / leaf, options);
    }
    throw InputError::At(path.string(), "", "a folder holding gaze_positions.csv or [segments/1/]livedata.json.gz",
                         "neither");
  }
  if (!fs::exists(path, ec)) throw IoError(fmt::format("{}: no such file or folder", path.string()));
  const std::string name = text::ToLower(path.filename().string());
  const auto ends_with = [&](std::string_view suffix) {
    return name.size() >= suffix.size() && name.compare(name.size() - suffix.size(), suffix.size(), suffix) == 0;
  };
  if (ends_with(".toml")) return ReadDescriptor(path, options);
  if (ends_with(".json.gz") || ends_with(".json")) return ReadTobiiLivedata(path, options);
  if (ends_with(".txt")) return ReadSmiText(path, options);
  if (ends_with(".csv") || ends_with(".tsv")) {
    if (options.csv_mapping) return ReadGazeCsv(path, *options.csv_mapping, options);
    if (HeaderLooksLikePupil(path)) return ReadPupilGazeCsv(path, options);
    throw InputError::At(path.string(), "line 1",
                         "a Pupil Player header (confidence, norm_pos_x, ...) or GazeReadOptions::csv_mapping",
                         "another header");
  }
  throw InputError::At(path.string(), "", "a .csv, .txt, .json[.gz] or .toml gaze file", "unknown extension");
}

}  // namespace handpose::io
