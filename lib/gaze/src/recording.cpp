#include "handpose/core/config_keys.hpp"
#include "handpose/gaze/recording.hpp"
#include "handpose/gaze/prepare.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include <fmt/format.h>
#include <toml++/toml.h>

#include "handpose/core/atomic_file.hpp"
#include "handpose/core/error.hpp"
#include "handpose/core/logging.hpp"
#include "handpose/io/formats.hpp"

namespace handpose::gaze {
namespace fs = std::filesystem;

namespace {

std::string Where(const fs::path& file, const toml::source_region& src) {
  return src.begin.line > 0 ? fmt::format("{}:{}", file.string(), src.begin.line) : file.string();
}

void CheckKeys(const toml::table& t, const std::set<std::string>& allowed, const fs::path& file,
               const std::string& table) {
  RejectUnknownKeys(t, std::vector<std::string>(allowed.begin(), allowed.end()),
                    table.empty() ? file.string() : fmt::format("{}: [{}]", file.string(), table));
}

std::string GetString(const toml::table& t, const std::string& key, const fs::path& file, const std::string& table,
                      const std::string& fallback = "") {
  const toml::node* n = t.get(key);
  if (!n) return fallback;
  if (!n->is_string())
    throw ConfigError(fmt::format("{}: '{}{}' must be a string", Where(file, n->source()),
                                  table.empty() ? "" : table + ".", key));
  return std::string(*n->as_string());
}

std::optional<double> GetNumber(const toml::table& t, const std::string& key, const fs::path& file,
                                const std::string& table) {
  const toml::node* n = t.get(key);
  if (!n) return std::nullopt;
  if (auto v = n->value<double>()) return *v;
  throw ConfigError(fmt::format("{}: '{}{}' must be a number", Where(file, n->source()),
                                table.empty() ? "" : table + ".", key));
}

// An entry given either as `key = "file"` or as a table `[key] file = "..."` with extra keys.
const toml::table* Section(const toml::table& root, const std::string& key, std::string* file_value,
                           const fs::path& file) {
  const toml::node* n = root.get(key);
  if (!n) return nullptr;
  if (n->is_string()) {
    *file_value = std::string(*n->as_string());
    return nullptr;
  }
  if (!n->is_table()) throw ConfigError(fmt::format("{}: '{}' must be a file name or a table", Where(file, n->source()), key));
  return n->as_table();
}

fs::path Resolve(const fs::path& base, const std::string& p) {
  if (p.empty()) return {};
  const fs::path q(p);
  return q.is_absolute() ? q : base / q;
}

std::vector<std::string> SplitCsvLine(const std::string& line) {
  std::vector<std::string> out;
  std::string cell;
  std::istringstream in(line);
  while (std::getline(in, cell, ',')) {
    while (!cell.empty() && (cell.back() == '\r' || cell.back() == ' ')) cell.pop_back();
    while (!cell.empty() && cell.front() == ' ') cell.erase(cell.begin());
    out.push_back(cell);
  }
  if (!line.empty() && line.back() == ',') out.emplace_back();
  return out;
}

// The optional `object` column of an annotation CSV (io's reader ignores it), by line.
std::map<std::size_t, std::string> ReadAnnotationObjectColumn(const fs::path& path) {
  std::map<std::size_t, std::string> out;
  std::ifstream in(path);
  std::string line;
  if (!std::getline(in, line)) return out;
  const auto header = SplitCsvLine(line);
  const auto it = std::find(header.begin(), header.end(), "object");
  if (it == header.end()) return out;
  const auto col = static_cast<std::size_t>(it - header.begin());
  std::size_t line_no = 1;
  while (std::getline(in, line)) {
    ++line_no;
    const auto cells = SplitCsvLine(line);
    if (col < cells.size()) out[line_no] = cells[col];
  }
  return out;
}

// A descriptor file, or the recording.toml inside a folder; IoError when absent.
fs::path DescriptorPath(const fs::path& path_in) {
  const fs::path path = fs::is_directory(path_in) ? path_in / kRecordingDescriptorName : path_in;
  if (!fs::exists(path)) throw IoError(fmt::format("{}: no such recording descriptor", path.string()));
  return path;
}

toml::table ParseDescriptor(const fs::path& path) {
  try {
    return toml::parse(ReadFile(path), path.string());
  } catch (const toml::parse_error& e) {
    throw ConfigError(fmt::format("{}:{}:{}: invalid TOML: {}", path.string(), e.source().begin.line,
                                  e.source().begin.column, e.description()));
  }
}

// The optional `classes` array (grasp names, id = index + 1); empty when absent.
std::vector<std::string> ClassNames(const toml::table& root, const fs::path& path) {
  std::vector<std::string> names;
  if (const toml::node* n = root.get("classes")) {
    const toml::array* a = n->as_array();
    if (!a) throw ConfigError(fmt::format("{}: 'classes' must be an array of grasp names", Where(path, n->source())));
    for (const auto& e : *a) {
      if (!e.is_string()) throw ConfigError(fmt::format("{}: 'classes' entries must be strings", Where(path, e.source())));
      names.emplace_back(*e.as_string());
    }
  }
  return names;
}

}  // namespace

GraspRecordingDescriptor ReadGraspRecordingDescriptor(const fs::path& path_in) {
  const fs::path path = DescriptorPath(path_in);
  const toml::table root = ParseDescriptor(path);
  CheckKeys(root,
            {"format", "version", "trial", "subject", "object", "classes", "camera_hfov_deg", "video", "gaze",
             "annotations", "boxes", "hand_masks", "truth", "experiment", "seed", "frame_width_px",
             "frame_height_px", "notes"},
            path, "");
  const fs::path base = path.parent_path();
  GraspRecordingDescriptor d;
  d.path = path;
  const std::string format = GetString(root, "format", path, "");
  if (!format.empty() && format != io::kGraspRecordingFormat)
    throw ConfigError(fmt::format("{}: format: expected '{}', got '{}'", path.string(), io::kGraspRecordingFormat, format));
  d.trial = GetString(root, "trial", path, "", fs::absolute(path).parent_path().filename().string());
  d.subject = GetString(root, "subject", path, "");
  d.object = GetString(root, "object", path, "");
  if (auto v = GetNumber(root, "camera_hfov_deg", path, "")) d.camera_hfov_deg = *v;
  if (!(d.camera_hfov_deg > 0 && d.camera_hfov_deg < 180))
    throw ConfigError(fmt::format("{}: camera_hfov_deg: expected 0 < value < 180, got {}", path.string(), d.camera_hfov_deg));
  d.class_names = ClassNames(root, path);
  if (d.class_names.empty()) d.class_names = io::ThesisGraspNames();

  std::string file;
  if (const toml::table* t = Section(root, "video", &file, path)) {
    CheckKeys(*t, {"file", "timestamps", "fps", "start_s", "codec", "width_px", "height_px"}, path, "video");
    file = GetString(*t, "file", path, "video");
    d.video_timestamps = Resolve(base, GetString(*t, "timestamps", path, "video"));
    d.video_fps = GetNumber(*t, "fps", path, "video");
    if (auto v = GetNumber(*t, "start_s", path, "video")) d.video_start_s = *v;
  }
  if (file.empty()) throw ConfigError(fmt::format("{}: missing 'video' (a file name or [video] file = ...)", path.string()));
  d.video = Resolve(base, file);
  file.clear();
  if (const toml::table* t = Section(root, "gaze", &file, path)) {
    CheckKeys(*t, {"file", "format", "rate_hz"}, path, "gaze");
    file = GetString(*t, "file", path, "gaze");
    d.gaze_format = GetString(*t, "format", path, "gaze");
  }
  if (file.empty()) throw ConfigError(fmt::format("{}: missing 'gaze' (a file name or [gaze] file = ...)", path.string()));
  d.gaze = Resolve(base, file);
  file.clear();
  if (const toml::table* t = Section(root, "annotations", &file, path)) {
    CheckKeys(*t, {"file"}, path, "annotations");
    file = GetString(*t, "file", path, "annotations");
  }
  if (file.empty())
    throw ConfigError(fmt::format("{}: missing 'annotations' (a file name or [annotations] file = ...)", path.string()));
  d.annotations = Resolve(base, file);
  file.clear();
  if (const toml::table* t = Section(root, "boxes", &file, path)) {
    CheckKeys(*t, {"file"}, path, "boxes");
    file = GetString(*t, "file", path, "boxes");
  }
  d.boxes = Resolve(base, file);
  file.clear();
  if (const toml::table* t = Section(root, "hand_masks", &file, path)) {
    CheckKeys(*t, {"dir", "pattern"}, path, "hand_masks");
    file = GetString(*t, "dir", path, "hand_masks");
    d.hand_mask_pattern = GetString(*t, "pattern", path, "hand_masks", d.hand_mask_pattern);
  }
  d.hand_masks = Resolve(base, file);
  return d;
}

VrRecordingInput ReadVrRecordingDescriptor(const fs::path& path_in) {
  const fs::path path = DescriptorPath(path_in);
  const toml::table root = ParseDescriptor(path);
  CheckKeys(root,
            {"format", "version", "experiment", "trial", "subject", "object", "classes", "notes", "frame_rate_hz",
             "tracking_frame", "leap", "gaze3d", "objects", "annotations", "truth", "seed"},
            path, "");
  const std::string format = GetString(root, "format", path, "");
  if (format != io::kVrGraspRecordingFormat)
    throw ConfigError(fmt::format("{}: format: expected '{}', got '{}'", path.string(), io::kVrGraspRecordingFormat, format));
  const fs::path base = path.parent_path();
  VrRecordingInput in;
  in.trial = GetString(root, "trial", path, "", fs::absolute(path).parent_path().filename().string());
  in.subject = GetString(root, "subject", path, "");
  in.object = GetString(root, "object", path, "");
  in.class_names = ClassNames(root, path);
  const auto need_file = [&](const std::string& key, std::set<std::string> allowed) {
    std::string file;
    if (const toml::table* t = Section(root, key, &file, path)) {
      allowed.insert("file");
      CheckKeys(*t, allowed, path, key);
      file = GetString(*t, "file", path, key);
    }
    if (file.empty()) throw ConfigError(fmt::format("{}: '{}' (file) is required for a VR recording", path.string(), key));
    const fs::path p = Resolve(base, file);
    if (!fs::exists(p)) throw IoError(fmt::format("{}: {}.file: no such file {}", path.string(), key, p.string()));
    return p;
  };
  in.leap = need_file("leap", {});
  in.gaze3d = need_file("gaze3d", {"rate_hz"});
  in.annotations = need_file("annotations", {});
  return in;
}

std::vector<fs::path> FindGraspRecordings(const fs::path& dir) {
  if (!fs::exists(dir)) throw IoError(fmt::format("{}: no such folder", dir.string()));
  if (fs::is_regular_file(dir)) return {dir};
  if (fs::exists(dir / kRecordingDescriptorName)) return {dir / kRecordingDescriptorName};
  std::vector<fs::path> out;
  for (const auto& e : fs::directory_iterator(dir)) {
    if (!e.is_directory()) continue;
    if (fs::exists(e.path() / kRecordingDescriptorName)) {
      out.push_back(e.path() / kRecordingDescriptorName);
      continue;
    }
    for (const auto& e2 : fs::directory_iterator(e.path()))
      if (e2.is_directory() && fs::exists(e2.path() / kRecordingDescriptorName))
        out.push_back(e2.path() / kRecordingDescriptorName);
  }
  std::sort(out.begin(), out.end());
  if (out.empty())
    throw InputError::At(dir.string(), "", fmt::format("a {} in the folder or in its subfolders", kRecordingDescriptorName),
                         "none");
  return out;
}

double GraspRecording::AnnotationToClock(double value) const {
  if (annotations.unit == io::AnnotationUnit::kFrames) {
    const auto k = static_cast<std::size_t>(std::clamp<double>(std::round(value), 0, video.frame_times_s.size() - 1));
    return video.frame_times_s[k];
  }
  return video.frame_times_s.front() + value;
}

std::int64_t GraspRecording::NearestFrame(double clock_s) const {
  const auto& t = video.frame_times_s;
  auto it = std::lower_bound(t.begin(), t.end(), clock_s);
  if (it == t.begin()) return 0;
  if (it == t.end()) return static_cast<std::int64_t>(t.size()) - 1;
  const auto k = it - t.begin();
  return (clock_s - t[k - 1] <= t[k] - clock_s) ? k - 1 : k;
}

const io::ObjectBox* GraspRecording::BoxNear(std::int64_t frame, const std::string& object,
                                             std::int64_t hold_frames) const {
  if (const auto* b = boxes.Find(frame, object)) return b;
  for (std::int64_t d = 1; d <= hold_frames; ++d) {
    if (const auto* b = boxes.Find(frame - d, object)) return b;
    if (const auto* b = boxes.Find(frame + d, object)) return b;
  }
  return nullptr;
}

GraspRecording LoadGraspRecording(const GraspRecordingDescriptor& d, const RecordingLoadOptions& options) {
  GraspRecording r;
  r.descriptor = d;
  VideoOptions vo;
  vo.timestamps = d.video_timestamps;
  vo.fps = d.video_fps;
  vo.start_time_s = d.video_start_s;
  r.video = ProbeVideo(d.video, vo);

  io::GazeReadOptions go;
  go.frame_size = r.frame_size();
  go.out_of_frame = options.out_of_frame;
  if (!d.gaze_format.empty()) {
    if (d.gaze_format == "pupil") go.format = io::GazeFormat::kPupilCsv;
    else if (d.gaze_format == "smi") go.format = io::GazeFormat::kSmiText;
    else if (d.gaze_format == "tobii") go.format = io::GazeFormat::kTobiiLivedata;
    else throw ConfigError(fmt::format("{}: gaze.format: expected pupil, smi or tobii, got '{}'", d.path.string(), d.gaze_format));
  }
  r.gaze = io::ReadGaze(d.gaze, go);
  for (const auto& line : r.gaze.repair_log) LogInfo("{}: {}", d.gaze.string(), line);
  if (r.gaze.samples.empty()) throw InputError::At(d.gaze.string(), "", "gaze samples", "none");
  // Tobii gives video-time sync points; the others share the clock with the timestamps file.
  const double video_end = r.video.end_time_s();
  const double gaze_end = VideoTimeFromDeviceTime(r.gaze, r.gaze.samples.back().time_s);
  if (gaze_end > video_end + options.max_gaze_overrun_s) {
    const auto last_valid = std::find_if(r.gaze.samples.begin(), r.gaze.samples.end(),
                                         [&](const io::GazeSample& s) { return VideoTimeFromDeviceTime(r.gaze, s.time_s) > video_end; });
    throw InputError::At(d.video.string(), fmt::format("frame {}", r.video.num_frames),
                         fmt::format("a video covering the gaze log {} (to t = {:.3f} s)", d.gaze.string(), gaze_end),
                         fmt::format("the video ends at t = {:.3f} s after {} frames; gaze sample {} at t = {:.3f} s is past it",
                                     video_end, r.video.num_frames, last_valid - r.gaze.samples.begin(),
                                     VideoTimeFromDeviceTime(r.gaze, last_valid->time_s)));
  }

  // Annotations: read once to learn the unit, then with the recording length in that unit.
  const io::GraspAnnotationSet probe = io::ReadGraspAnnotations(d.annotations, {d.class_names, std::nullopt});
  io::AnnotationReadOptions ao;
  ao.grasp_names = d.class_names;
  ao.recording_length = probe.unit == io::AnnotationUnit::kFrames
                            ? static_cast<double>(r.video.num_frames)
                            : video_end - r.video.frame_times_s.front();
  io::GraspAnnotationSet all = io::ReadGraspAnnotations(d.annotations, ao);
  std::set<std::string> trials;
  for (const auto& a : all.items) trials.insert(a.trial);
  r.annotations = all;
  r.annotations.items.clear();
  for (const auto& a : all.items)
    if (a.trial == d.trial) r.annotations.items.push_back(a);
  if (r.annotations.items.empty()) {
    if (trials.size() == 1) {
      LogWarn("{}: annotations name trial '{}', the descriptor '{}'; using them", d.annotations.string(), *trials.begin(),
              d.trial);
      r.annotations.items = all.items;
    } else {
      throw InputError::At(d.annotations.string(), "", fmt::format("grasps of trial '{}'", d.trial),
                           fmt::format("{} grasps of {} other trials", all.items.size(), trials.size()));
    }
  }
  const auto objects = ReadAnnotationObjectColumn(d.annotations);
  for (const auto& a : r.annotations.items) {
    auto it = objects.find(a.line);
    r.annotation_objects.push_back(it != objects.end() && !it->second.empty() ? it->second : d.object);
  }

  if (!d.boxes.empty()) {
    io::ObjectBoxReadOptions bo;
    bo.frame_width_px = r.video.width_px;
    bo.frame_height_px = r.video.height_px;
    bo.num_frames = r.video.num_frames;
    r.boxes = io::ReadObjectBoxes(d.boxes, bo);
    // A single-object box file without a descriptor object: that object is the target.
    std::set<std::string> names;
    for (const auto& b : r.boxes.boxes) names.insert(b.object);
    for (std::size_t i = 0; i < r.annotation_objects.size(); ++i) {
      auto& o = r.annotation_objects[i];
      if (o.empty() && names.size() == 1) o = *names.begin();
      if (!names.count(o))
        throw InputError::At(d.annotations.string(), fmt::format("line {}", r.annotations.items[i].line),
                             fmt::format("a target object with boxes in {}", d.boxes.string()),
                             o.empty() ? std::string("no object (set 'object' in the descriptor or an object column)")
                                       : "'" + o + "'");
    }
  }
  return r;
}

}  // namespace handpose::gaze
