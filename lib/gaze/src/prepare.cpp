#include "handpose/gaze/prepare.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>
#include <optional>
#include <sstream>

#include <fmt/format.h>

#include "handpose/core/error.hpp"
#include "handpose/core/logging.hpp"
#include "handpose/core/progress.hpp"
#include "handpose/gaze/segmentation.hpp"
#include "handpose/gaze/video.hpp"

namespace handpose::gaze {
namespace fs = std::filesystem;

namespace {

std::int32_t Intern(std::vector<std::string>& table, const std::string& name) {
  const auto it = std::find(table.begin(), table.end(), name);
  if (it != table.end()) return static_cast<std::int32_t>(it - table.begin());
  table.push_back(name);
  return static_cast<std::int32_t>(table.size() - 1);
}

void CheckOptions(const PrepareOptions& o) {
  if (o.image_size_px < 8 || o.image_size_px > 1024)
    throw ConfigError(fmt::format("image size: expected 8..1024 px, got {}", o.image_size_px));
  if (o.crop_size_px < 0 || o.crop_size_px > 1024)
    throw ConfigError(fmt::format("crop size: expected 0..1024 px, got {}", o.crop_size_px));
  if (!(o.crop_fraction > 0 && o.crop_fraction <= 1))
    throw ConfigError(fmt::format("crop fraction: expected 0 < f <= 1, got {}", o.crop_fraction));
  if (!(o.min_confidence >= 0 && o.min_confidence <= 1))
    throw ConfigError(fmt::format("min confidence: expected 0..1, got {}", o.min_confidence));
  if (o.detector_cfg.empty() != o.detector_weights.empty())
    throw UsageError("a detector needs both a cfg and a weights file");
}

// Per frame: the annotation it belongs to, else the next one (the object about to be
// reached), else the previous one; -1 when the trial has no annotation.
std::vector<int> FrameAnnotation(const GraspRecording& rec) {
  const auto n = static_cast<std::size_t>(rec.video.num_frames);
  std::vector<int> out(n, -1);
  const auto& items = rec.annotations.items;
  std::vector<std::size_t> order(items.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return items[a].begin < items[b].begin; });
  std::size_t next = 0;
  for (std::size_t k = 0; k < n; ++k) {
    const double t = rec.video.frame_times_s[k];
    while (next < order.size() && rec.AnnotationToClock(items[order[next]].end) < t) ++next;
    if (next < order.size())
      out[k] = static_cast<int>(order[next]);
    else if (!order.empty())
      out[k] = static_cast<int>(order.back());
  }
  return out;
}

}  // namespace

std::vector<std::int32_t> FrameLabels(const GraspRecording& rec) {
  const auto n = static_cast<std::size_t>(rec.video.num_frames);
  std::vector<std::int32_t> label(n, 0);
  for (const auto& a : rec.annotations.items) {
    const double b = rec.AnnotationToClock(a.begin), e = rec.AnnotationToClock(a.end);
    // Frame-unit annotations map to exact frame times; a tiny tolerance keeps
    // second-unit ends that equal a frame time (up to rounding) inclusive.
    const double eps = 1e-9;
    for (std::size_t k = 0; k < n; ++k) {
      const double t = rec.video.frame_times_s[k];
      if (t >= b - eps && t <= e + eps) label[k] = a.grasp_id;
    }
  }
  return label;
}

io::GraspSamples PrepareGraspSamples(const fs::path& descriptor, const PrepareOptions& options, PrepareSummary* summary) {
  return PrepareGraspSamples(std::vector<fs::path>{descriptor}, options, summary);
}

io::GraspSamples PrepareGraspSamples(const std::vector<fs::path>& descriptors, const PrepareOptions& o,
                                     PrepareSummary* summary) {
  CheckOptions(o);
  if (descriptors.empty()) throw UsageError("no recordings to prepare");
  PrepareSummary local;
  PrepareSummary& sum = summary ? *summary : local;
  std::optional<HandSegmenter> segmenter;
  if (!o.segmenter.empty() && o.images) segmenter = HandSegmenter::Load(o.segmenter);
  std::optional<DarknetDetector> detector;
  if (!o.detector_cfg.empty()) detector.emplace(o.detector_cfg, o.detector_weights, o.detector);
  const int crop_size = o.crop_size_px > 0 ? o.crop_size_px : o.image_size_px;

  io::GraspSamples out;
  out.class_names = {"idle"};
  std::vector<float> gaze_rows;  // N x 2, row-major, appended per recording
  std::vector<std::string> first_classes;
  for (const fs::path& dpath : descriptors) {
    const GraspRecordingDescriptor d = ReadGraspRecordingDescriptor(dpath);
    GraspRecording rec = LoadGraspRecording(d, o.load);
    if (first_classes.empty()) {
      first_classes = d.class_names;
      out.class_names.insert(out.class_names.end(), d.class_names.begin(), d.class_names.end());
    } else if (d.class_names != first_classes) {
      throw InputError::At(d.path.string(), "classes", fmt::format("the classes of {}", descriptors.front().string()),
                           "a different class list");
    }
    if (std::find(out.trial_names.begin(), out.trial_names.end(), d.trial) != out.trial_names.end())
      throw InputError::At(d.path.string(), "trial", "a trial name not used by another recording", "'" + d.trial + "'");
    sum.recordings.push_back(d.path.string());
    out.provenance.AddInput(d.path);
    out.provenance.AddInput(d.gaze);
    out.provenance.AddInput(d.annotations);
    if (!d.boxes.empty()) out.provenance.AddInput(d.boxes);

    const auto n = static_cast<std::size_t>(rec.video.num_frames);
    const std::int32_t trial = Intern(out.trial_names, d.trial);
    const std::int32_t subject = Intern(out.subject_names, d.subject.empty() ? "subject" : d.subject);
    const std::vector<std::int32_t> labels = FrameLabels(rec);
    const std::vector<int> frame_annotation = FrameAnnotation(rec);

    // Target object per frame (the box the gaze is expressed against).
    std::vector<std::string> frame_object(n, d.object);
    for (std::size_t k = 0; k < n; ++k)
      if (frame_annotation[k] >= 0) frame_object[k] = rec.annotation_objects[static_cast<std::size_t>(frame_annotation[k])];
    std::vector<std::int32_t> touch(n, -1);
    for (std::size_t k = 0; k < n; ++k) {
      if (labels[k] == 0 || frame_annotation[k] < 0) continue;
      const auto& a = rec.annotations.items[static_cast<std::size_t>(frame_annotation[k])];
      if (a.touch) touch[k] = static_cast<std::int32_t>(rec.NearestFrame(rec.AnnotationToClock(*a.touch)));
    }

    // Gaze per frame: frame times into the gaze device clock (Tobii sync points).
    std::vector<double> gaze_frame_times(n);
    for (std::size_t k = 0; k < n; ++k) gaze_frame_times[k] = DeviceTimeFromVideoTime(rec.gaze, rec.video.frame_times_s[k]);
    if (n < 2) throw InputError::At(d.video.string(), "", "at least two frames", std::to_string(n));
    FrameResampleOptions ro;
    ro.method = o.resampling;
    ro.min_confidence = o.min_confidence;
    const std::vector<FrameGaze> per_frame = ResampleToFrames(rec.gaze, gaze_frame_times, ro);

    // Frames, crops and (with a detector) boxes in one decoding pass.
    const bool decode = o.images || detector.has_value();
    std::vector<std::uint8_t> images, crops;
    BoxTrackBuilder built;
    built.class_id = o.detector_class;
    built.object = d.object;
    if (decode) {
      VideoReader reader(d.video);
      Progress progress("frames of " + d.trial, static_cast<std::int64_t>(n), "frames");
      Image frame;
      std::optional<Eigen::Vector2d> last_centroid;
      for (std::size_t k = 0; k < n; ++k) {
        ThrowIfInterrupted();
        if (!reader.Next(&frame))
          throw InputError::At(d.video.string(), fmt::format("frame {}", k), fmt::format("{} frames", n),
                               "the stream ended early on the second pass");
        if (detector) {
          const auto before = built.track.boxes.size();
          built.Add(static_cast<std::int64_t>(k), detector->Detect(frame), frame.width_px, frame.height_px);
          if (built.track.boxes.size() == before) ++sum.detector_frames_without_box;
        }
        if (o.images) {
          const Image small = Resize(frame, o.image_size_px, o.image_size_px);
          images.insert(images.end(), small.data.begin(), small.data.end());
          if (segmenter) {
            const auto c = MaskCentroid(segmenter->Segment(frame));
            if (c) last_centroid = c;
            else ++sum.crops_without_hand;
            const Eigen::Vector2d centre =
                last_centroid.value_or(Eigen::Vector2d(frame.width_px / 2.0, frame.height_px / 2.0));
            const double side = o.crop_fraction * std::min(frame.width_px, frame.height_px);
            const Image crop = CropSquare(frame, centre, side, crop_size, crop_size);
            crops.insert(crops.end(), crop.data.begin(), crop.data.end());
          }
        }
        progress.Advance();
      }
      progress.Finish();
    }
    if (detector) {
      rec.boxes = built.track;
      rec.boxes.source = o.detector_weights;
    }
    if (rec.boxes.boxes.empty())
      throw InputError::At(d.path.string(), "boxes",
                           "object boxes (a boxes file in the descriptor, or a Darknet detector)", "none");

    // Gaze relative to the target box's upper-left corner; a missing box reuses the
    // last one up to box_hold_frames back (causal, as a live detector would).
    const io::FrameSize fsize = rec.frame_size();
    for (std::size_t k = 0; k < n; ++k) {
      float gx = NAN, gy = NAN;
      std::uint8_t ok = 0;
      if (!per_frame[k].missing) {
        const io::ObjectBox* box = nullptr;
        for (std::size_t back = 0; back <= o.box_hold_frames && back <= k && !box; ++back)
          box = rec.boxes.Find(static_cast<std::int64_t>(k - back), frame_object[k]);
        if (box) {
          const Eigen::Vector2d rel = GazeRelativeToBox(per_frame[k].position_norm, *box, fsize);
          gx = static_cast<float>(rel.x());
          gy = static_cast<float>(rel.y());
          ok = 1;
        }
      }
      gaze_rows.push_back(gx);
      gaze_rows.push_back(gy);
      out.gaze_valid.push_back(ok);
      sum.gaze_valid_frames += ok;
      out.label.push_back(labels[k]);
      out.trial.push_back(trial);
      out.subject.push_back(subject);
      out.object.push_back(Intern(out.object_names, frame_object[k].empty() ? "object" : frame_object[k]));
      out.frame_index.push_back(static_cast<std::int32_t>(k));
      out.touch_frame.push_back(touch[k]);
      out.time_s.push_back(rec.video.frame_times_s[k] - rec.video.frame_times_s.front());
      sum.grasp_frames += labels[k] != 0;
    }
    sum.frames += static_cast<std::int64_t>(n);
    out.image.insert(out.image.end(), images.begin(), images.end());
    out.hand_crop.insert(out.hand_crop.end(), crops.begin(), crops.end());
    LogInfo("{}: {} frames ({} in grasps), gaze on {} frames, {} grasps", d.trial, n,
            std::count_if(labels.begin(), labels.end(), [](std::int32_t l) { return l != 0; }),
            std::count(out.gaze_valid.end() - static_cast<std::ptrdiff_t>(n), out.gaze_valid.end(), 1),
            rec.annotations.items.size());
  }
  if (o.images) {
    out.image_height = out.image_width = o.image_size_px;
    if (segmenter) out.crop_height = out.crop_width = crop_size;
  }
  out.gaze_rel.resize(static_cast<Eigen::Index>(out.gaze_valid.size()), 2);
  std::copy(gaze_rows.begin(), gaze_rows.end(), out.gaze_rel.data());
  io::ValidateGraspSamples(out);
  return out;
}

// --- VR ------------------------------------------------------------------------------

std::vector<Gaze3dSample> ReadGaze3dCsv(const fs::path& path) {
  std::ifstream in(path);
  if (!in) throw IoError(fmt::format("{}: cannot open 3-D gaze CSV", path.string()));
  std::string line;
  if (!std::getline(in, line)) throw InputError::At(path.string(), "line 1", "a header time_s,x_mm,y_mm,z_mm[,confidence]", "an empty file");
  auto split = [](const std::string& s) {
    std::vector<std::string> cells;
    std::string c;
    std::istringstream ss(s);
    while (std::getline(ss, c, ',')) {
      while (!c.empty() && (c.back() == '\r' || c.back() == ' ')) c.pop_back();
      while (!c.empty() && c.front() == ' ') c.erase(c.begin());
      cells.push_back(c);
    }
    return cells;
  };
  const auto header = split(line);
  auto col = [&](const std::string& name, bool required) -> int {
    const auto it = std::find(header.begin(), header.end(), name);
    if (it == header.end()) {
      if (required)
        throw InputError::At(path.string(), "line 1", fmt::format("a column '{}' (header time_s,x_mm,y_mm,z_mm[,confidence])", name),
                             "'" + line + "'");
      return -1;
    }
    return static_cast<int>(it - header.begin());
  };
  const int ct = col("time_s", true), cx = col("x_mm", true), cy = col("y_mm", true), cz = col("z_mm", true);
  const int cc = col("confidence", false);
  std::vector<Gaze3dSample> out;
  std::size_t line_no = 1;
  while (std::getline(in, line)) {
    ++line_no;
    if (line.find_first_not_of(" \r\t") == std::string::npos) continue;
    const auto cells = split(line);
    auto num = [&](int c, const char* what) {
      if (c >= static_cast<int>(cells.size()))
        throw InputError::At(path.string(), fmt::format("line {}", line_no), fmt::format("{} fields", header.size()),
                             std::to_string(cells.size()));
      const std::string& s = cells[static_cast<std::size_t>(c)];
      char* end = nullptr;
      const double v = std::strtod(s.c_str(), &end);
      if (s.empty() || *end != '\0' || !std::isfinite(v))
        throw InputError::At(path.string(), fmt::format("line {}", line_no), fmt::format("a finite number for {}", what),
                             "'" + s + "'");
      return v;
    };
    Gaze3dSample g;
    g.time_s = num(ct, "time_s");
    g.point_mm = {num(cx, "x_mm"), num(cy, "y_mm"), num(cz, "z_mm")};
    if (cc >= 0) {
      g.confidence = num(cc, "confidence");
      if (g.confidence < 0 || g.confidence > 1)
        throw InputError::At(path.string(), fmt::format("line {}", line_no), "confidence in [0, 1]", fmt::format("{}", g.confidence));
    }
    if (!out.empty() && g.time_s < out.back().time_s)
      throw InputError::At(path.string(), fmt::format("line {}", line_no), "times in increasing order",
                           fmt::format("{} after {}", g.time_s, out.back().time_s));
    out.push_back(g);
  }
  if (out.empty()) throw InputError::At(path.string(), "", "at least one gaze sample", "none");
  return out;
}

io::GraspSamples PrepareVrSamples(const VrRecordingInput& in, const VrPrepareOptions& o, PrepareSummary* summary) {
  if (!(o.fps > 0)) throw ConfigError(fmt::format("VR row rate: expected fps > 0, got {}", o.fps));
  PrepareSummary local;
  PrepareSummary& sum = summary ? *summary : local;
  const io::LeapRecording leap = io::ReadLeapRecording(in.leap);
  const std::vector<Gaze3dSample> gaze = ReadGaze3dCsv(in.gaze3d);
  if (leap.frames.empty()) throw InputError::At(in.leap.string(), "", "Leap frames", "none");
  const double t0 = leap.frames.front().time_s, t1 = leap.frames.back().time_s;
  const double dt = 1.0 / o.fps, gap = o.max_gap_s > 0 ? o.max_gap_s : 0.5 * dt;
  const auto n = static_cast<std::size_t>(std::floor((t1 - t0) / dt + 1e-9)) + 1;
  const std::vector<std::string> classes = in.class_names.empty() ? io::ThesisGraspNames() : in.class_names;

  // Annotations in seconds from the first Leap frame, or row indices.
  const io::GraspAnnotationSet probe = io::ReadGraspAnnotations(in.annotations, {classes, std::nullopt});
  io::AnnotationReadOptions ao{classes, probe.unit == io::AnnotationUnit::kFrames ? static_cast<double>(n) : (t1 - t0) + dt};
  const io::GraspAnnotationSet ann = io::ReadGraspAnnotations(in.annotations, ao);
  for (const auto& a : ann.items) sum.rejected_grasps += !a.reject.empty();
  auto to_time = [&](double v) { return ann.unit == io::AnnotationUnit::kFrames ? v * dt : v; };

  // Leap frames with a usable 24-D vector, by time.
  std::vector<std::pair<double, io::LeapHandVector>> hands;
  for (const auto& f : leap.frames)
    if (auto v = io::Leap24DVector(f, o.leap)) hands.emplace_back(f.time_s, *v);
  if (hands.empty())
    throw InputError::At(in.leap.string(), "", "frames with a complete hand (palm, normal, wrist, five fingertips)", "none");
  std::vector<std::size_t> usable_gaze;
  for (std::size_t i = 0; i < gaze.size(); ++i)
    if (gaze[i].confidence >= o.min_confidence) usable_gaze.push_back(i);
  if (usable_gaze.empty())
    throw InputError::At(in.gaze3d.string(), "", fmt::format("gaze samples with confidence >= {}", o.min_confidence), "none");

  io::GraspSamples out;
  out.class_names = {"idle"};
  out.class_names.insert(out.class_names.end(), classes.begin(), classes.end());
  out.trial_names = {in.trial.empty() ? in.leap.stem().string() : in.trial};
  out.subject_names = {in.subject.empty() ? "subject" : in.subject};
  out.object_names = {in.object.empty() ? "object" : in.object};
  std::vector<float> hand_rows, gaze_rows;
  std::size_t h = 0, g = 0;
  for (std::size_t k = 0; k < n; ++k) {
    const double t = t0 + static_cast<double>(k) * dt;
    while (h + 1 < hands.size() && std::abs(hands[h + 1].first - t) <= std::abs(hands[h].first - t)) ++h;
    while (g + 1 < usable_gaze.size() &&
           std::abs(gaze[usable_gaze[g + 1]].time_s - t) <= std::abs(gaze[usable_gaze[g]].time_s - t))
      ++g;
    if (std::abs(hands[h].first - t) > gap || std::abs(gaze[usable_gaze[g]].time_s - t) > gap) continue;
    std::int32_t label = 0, touch = -1;
    const double rel = t - t0;
    bool rejected = false;
    for (const auto& a : ann.items)
      if (rel >= to_time(a.begin) - 1e-9 && rel <= to_time(a.end) + 1e-9) {
        label = a.grasp_id;
        rejected = !a.reject.empty();
        if (a.touch) touch = static_cast<std::int32_t>(std::lround(to_time(*a.touch) / dt));
      }
    // A rejected grasp (§7.1) is left out entirely: its label may not be the grasp performed,
    // and labelling its frames idle would teach the network that reaching is idle.
    if (rejected) {
      ++sum.rejected_rows;
      continue;
    }
    out.label.push_back(label);
    out.trial.push_back(0);
    out.subject.push_back(0);
    out.object.push_back(0);
    out.frame_index.push_back(static_cast<std::int32_t>(k));
    out.touch_frame.push_back(touch);
    out.time_s.push_back(rel);
    for (double v : hands[h].second) hand_rows.push_back(static_cast<float>(v));
    for (int c = 0; c < 3; ++c) gaze_rows.push_back(static_cast<float>(gaze[usable_gaze[g]].point_mm[c]));
    sum.grasp_frames += label != 0;
  }
  if (out.label.empty())
    throw InputError::At(in.leap.string() + " + " + in.gaze3d.string(), "", "rows with both a hand and a gaze point",
                         "no overlap in time");
  const auto rows = static_cast<Eigen::Index>(out.label.size());
  out.vr_hand.resize(rows, io::kVrHandDims);
  std::copy(hand_rows.begin(), hand_rows.end(), out.vr_hand.data());
  out.vr_gaze.resize(rows, 3);
  std::copy(gaze_rows.begin(), gaze_rows.end(), out.vr_gaze.data());
  sum.frames += rows;
  sum.recordings.push_back(in.leap.string());
  out.provenance.AddInput(in.leap);
  out.provenance.AddInput(in.gaze3d);
  out.provenance.AddInput(in.annotations);
  io::ValidateGraspSamples(out);
  return out;
}

}  // namespace handpose::gaze
