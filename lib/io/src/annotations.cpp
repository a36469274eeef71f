#include "handpose/io/annotations.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <optional>

#include "handpose/core/text_fields.hpp"
#include "handpose/core/error.hpp"
#include "handpose/core/input_limits.hpp"

namespace handpose::io {

namespace fs = std::filesystem;
using text::LineLabel;

namespace {

// Lower case with ' ', '-' and '_' removed, so "Body Normal" == "body_normal".
std::string NameKey(std::string_view s) {
  std::string out;
  for (const char c : text::ToLower(text::TrimView(s))) {
    if (c != ' ' && c != '-' && c != '_') out.push_back(c);
  }
  return out;
}

struct Csv {
  std::string file;
  std::vector<std::string> lines;
  text::ColumnIndex cols;
  char delim = ',';

  explicit Csv(const fs::path& path) : file(path.string()), lines(text::ReadLines(path)) {
    if (lines.empty() || text::TrimView(lines[0]).empty()) {
      throw InputError::At(file, "line 1", "a header row", "an empty file");
    }
    cols = text::ColumnIndex(text::SplitFields(lines[0], delim));
  }
  std::size_t Need(std::string_view name) const {
    if (auto i = cols.Find(name)) return *i;
    throw InputError::At(file, "line 1 (header)", fmt::format("a column '{}'", name),
                         fmt::format("columns [{}]", cols.Joined()));
  }
  std::vector<std::string> Row(std::size_t line) const {
    auto f = text::SplitFields(lines[line], delim);
    if (f.size() != cols.names().size()) {
      throw InputError::At(file, LineLabel(line), fmt::format("{} fields as in the header", cols.names().size()),
                           fmt::format("{} fields", f.size()));
    }
    return f;
  }
  double Number(const std::vector<std::string>& row, std::size_t c, std::size_t line) const {
    const auto v = text::ParseDouble(row[c]);
    if (!v || !std::isfinite(*v)) {
      throw InputError::At(file, LineLabel(line), fmt::format("a finite number in column {}", input::Quote(cols.names()[c])),
                           input::Quote(row[c]));
    }
    return *v;
  }
  std::int64_t Integer(const std::vector<std::string>& row, std::size_t c, std::size_t line) const {
    const auto v = text::ParseInt(row[c]);
    if (!v) {
      throw InputError::At(file, LineLabel(line), fmt::format("an integer in column {}", input::Quote(cols.names()[c])),
                           input::Quote(row[c]));
    }
    return *v;
  }
};

}  // namespace

std::vector<std::string> ThesisGraspNames() {
  return {"body_normal", "body_backhand", "neck_normal", "top_precision", "top_wrapping"};
}

GraspAnnotationSet ReadGraspAnnotations(const fs::path& path, const AnnotationReadOptions& options) {
  const Csv csv(path);
  GraspAnnotationSet set;
  set.source = path;
  set.grasp_names = options.grasp_names;
  if (set.grasp_names.empty()) throw ConfigError(fmt::format("{}: no grasp names given", csv.file));

  const std::size_t c_trial = csv.Need("trial");
  const std::size_t c_grasp = csv.Need("grasp");
  std::size_t c_begin = 0, c_touch = 0, c_end = 0;
  if (csv.cols.Find("begin_s") || csv.cols.Find("end_s")) {
    set.unit = AnnotationUnit::kSeconds;
    c_begin = csv.Need("begin_s");
    c_touch = csv.Need("touch_s");
    c_end = csv.Need("end_s");
  } else if (csv.cols.Find("begin_frame") || csv.cols.Find("end_frame")) {
    set.unit = AnnotationUnit::kFrames;
    c_begin = csv.Need("begin_frame");
    c_touch = csv.Need("touch_frame");
    c_end = csv.Need("end_frame");
  } else {
    throw InputError::At(csv.file, "line 1 (header)",
                         "columns begin_s,touch_s,end_s (seconds) or begin_frame,touch_frame,end_frame (frames)",
                         fmt::format("columns [{}]", csv.cols.Joined()));
  }
  const std::optional<std::size_t> c_reject = csv.cols.Find("reject");
  const bool frames = set.unit == AnnotationUnit::kFrames;
  const char* unit_word = frames ? "frames" : "s";

  std::map<std::string, std::size_t> by_key;
  for (std::size_t i = 0; i < set.grasp_names.size(); ++i) by_key[NameKey(set.grasp_names[i])] = i;

  for (std::size_t line = 1; line < csv.lines.size(); ++line) {
    if (text::TrimView(csv.lines[line]).empty()) continue;
    const auto row = csv.Row(line);
    GraspAnnotation a;
    a.line = line + 1;
    a.trial = std::string(text::TrimView(row[c_trial]));
    if (a.trial.empty()) throw InputError::At(csv.file, LineLabel(line), "a trial name", "an empty cell");
    const std::string grasp(text::TrimView(row[c_grasp]));
    if (const auto id = text::ParseInt(grasp)) {
      if (*id < 1 || *id > static_cast<std::int64_t>(set.grasp_names.size())) {
        throw InputError::At(csv.file, LineLabel(line),
                             fmt::format("a grasp id in 1..{}", set.grasp_names.size()), input::Quote(grasp));
      }
      a.grasp_id = static_cast<int>(*id);
    } else {
      const auto it = by_key.find(NameKey(grasp));
      if (it == by_key.end()) {
        throw InputError::At(csv.file, LineLabel(line),
                             fmt::format("a grasp name among [{}] or an id", fmt::join(set.grasp_names, ", ")),
                             input::Quote(grasp));
      }
      a.grasp_id = static_cast<int>(it->second) + 1;
    }
    a.grasp_name = set.grasp_names[static_cast<std::size_t>(a.grasp_id - 1)];
    const auto value = [&](std::size_t c) {
      return frames ? static_cast<double>(csv.Integer(row, c, line)) : csv.Number(row, c, line);
    };
    a.begin = value(c_begin);
    a.end = value(c_end);
    if (!text::TrimView(row[c_touch]).empty()) a.touch = value(c_touch);
    if (c_reject) a.reject = std::string(text::TrimView(row[*c_reject]));
    const double touch = a.touch.value_or(a.begin);
    if (!(a.begin <= touch && touch <= a.end) || !(a.begin < a.end)) {
      throw InputError::At(csv.file, LineLabel(line), "begin <= touch <= end with begin < end",
                           fmt::format("begin {}, touch {}, end {} ({})", a.begin,
                                       a.touch ? fmt::format("{}", *a.touch) : std::string("-"), a.end, unit_word));
    }
    if (a.begin < 0) {
      throw InputError::At(csv.file, LineLabel(line), "a non-negative begin", fmt::format("{} {}", a.begin, unit_word));
    }
    if (options.recording_length) {
      const double len = *options.recording_length;
      const bool outside = frames ? a.end >= len : a.end > len;
      if (outside) {
        throw InputError::At(csv.file, LineLabel(line),
                             fmt::format("an end inside the recording ({} {} {})", frames ? "<" : "<=", len, unit_word),
                             fmt::format("end {} {}", a.end, unit_word));
      }
    }
    set.items.push_back(std::move(a));
  }

  // Overlap within a trial: sort a view by begin.
  std::vector<const GraspAnnotation*> view;
  for (const auto& a : set.items) view.push_back(&a);
  std::stable_sort(view.begin(), view.end(), [](const GraspAnnotation* x, const GraspAnnotation* y) {
    return x->trial != y->trial ? x->trial < y->trial : x->begin < y->begin;
  });
  for (std::size_t i = 1; i < view.size(); ++i) {
    const auto& p = *view[i - 1];
    const auto& q = *view[i];
    const bool overlap = frames ? q.begin <= p.end : q.begin < p.end;
    if (p.trial == q.trial && overlap) {
      throw InputError::At(csv.file, fmt::format("line {}", q.line),
                           fmt::format("annotations of trial {} that do not overlap", input::Quote(q.trial)),
                           fmt::format("begin {} inside line {} ({}..{})", q.begin, p.line, p.begin, p.end));
    }
  }
  return set;
}

const ObjectBox* ObjectBoxTrack::Find(std::int64_t frame, const std::string& object) const {
  const auto it = std::lower_bound(boxes.begin(), boxes.end(), std::make_pair(frame, &object),
                                   [](const ObjectBox& b, const std::pair<std::int64_t, const std::string*>& k) {
                                     return b.frame != k.first ? b.frame < k.first : b.object < *k.second;
                                   });
  if (it == boxes.end() || it->frame != frame || it->object != object) return nullptr;
  return &*it;
}

ObjectBoxTrack ReadObjectBoxes(const fs::path& path, const ObjectBoxReadOptions& options) {
  const Csv csv(path);
  const std::size_t c_frame = csv.Need("frame");
  const std::size_t c_x = csv.Need("x");
  const std::size_t c_y = csv.Need("y");
  const std::size_t c_w = csv.Need("w");
  const std::size_t c_h = csv.Need("h");
  const auto c_obj = csv.cols.Find("object");
  if (options.frame_width_px.has_value() != options.frame_height_px.has_value()) {
    throw ConfigError(fmt::format("{}: give both frame_width_px and frame_height_px or neither", csv.file));
  }
  ObjectBoxTrack track;
  track.source = path;
  std::vector<std::size_t> lines;
  for (std::size_t line = 1; line < csv.lines.size(); ++line) {
    if (text::TrimView(csv.lines[line]).empty()) continue;
    const auto row = csv.Row(line);
    ObjectBox b;
    b.frame = csv.Integer(row, c_frame, line);
    if (b.frame < 0) throw InputError::At(csv.file, LineLabel(line), "a frame index >= 0", input::Quote(row[c_frame]));
    if (options.num_frames && b.frame >= *options.num_frames) {
      throw InputError::At(csv.file, LineLabel(line), fmt::format("a frame index < {} (the video length)", *options.num_frames),
                           input::Quote(row[c_frame]));
    }
    b.x_px = csv.Number(row, c_x, line);
    b.y_px = csv.Number(row, c_y, line);
    b.w_px = csv.Number(row, c_w, line);
    b.h_px = csv.Number(row, c_h, line);
    if (c_obj) b.object = std::string(text::TrimView(row[*c_obj]));
    if (!(b.w_px > 0) || !(b.h_px > 0)) {
      throw InputError::At(csv.file, LineLabel(line), "a positive box width and height (px)",
                           fmt::format("w {}, h {}", b.w_px, b.h_px));
    }
    if (options.frame_width_px) {
      constexpr double kSlackPx = 1.0;
      const double W = *options.frame_width_px, H = *options.frame_height_px;
      if (b.x_px < -kSlackPx || b.y_px < -kSlackPx || b.x_px + b.w_px > W + kSlackPx || b.y_px + b.h_px > H + kSlackPx) {
        throw InputError::At(csv.file, LineLabel(line), fmt::format("a box inside the {}x{} px frame", W, H),
                             fmt::format("x {}..{}, y {}..{}", b.x_px, b.x_px + b.w_px, b.y_px, b.y_px + b.h_px));
      }
    }
    track.boxes.push_back(std::move(b));
    lines.push_back(line);
  }
  std::vector<std::size_t> order(track.boxes.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
    const auto& x = track.boxes[a];
    const auto& y = track.boxes[b];
    return x.frame != y.frame ? x.frame < y.frame : x.object < y.object;
  });
  std::vector<ObjectBox> sorted;
  sorted.reserve(order.size());
  for (std::size_t k = 0; k < order.size(); ++k) {
    if (k > 0) {
      const auto& p = track.boxes[order[k - 1]];
      const auto& q = track.boxes[order[k]];
      if (p.frame == q.frame && p.object == q.object) {
        throw InputError::At(csv.file, LineLabel(lines[order[k]]),
                             fmt::format("one box per frame and object (frame {}, object {})", q.frame, input::Quote(q.object)),
                             fmt::format("a second one (first at {})", LineLabel(lines[order[k - 1]])));
      }
    }
    sorted.push_back(track.boxes[order[k]]);
  }
  track.boxes = std::move(sorted);
  return track;
}

}  // namespace handpose::io
