// SMI iView/BeGaze raw-data text export: "##" header lines, one tab-separated
// column row, then SMP (sample) and MSG (message) rows. Times are in
// microseconds ("Time") or milliseconds ("RecordingTime [ms]"); the point of
// regard (POR) is in pixels with a top-left origin.
#include <fmt/format.h>

#include <cmath>

#include "gaze_internal.hpp"
#include "handpose/core/text_fields.hpp"
#include "handpose/core/error.hpp"
#include "handpose/core/logging.hpp"
#include "handpose/eyetracking/gaze.hpp"
#include "handpose/core/input_limits.hpp"

namespace handpose::io {

namespace fs = std::filesystem;
using text::LineLabel;
using text::TrimView;

namespace {

struct PorColumns {
  std::optional<std::size_t> x, y, event;
};

PorColumns FindPor(const text::ColumnIndex& c, char eye) {
  PorColumns p;
  const std::string word = eye == 'L' ? "Left" : eye == 'R' ? "Right" : "Binocular";
  p.x = c.FindAny({fmt::format("{} POR X [px]", eye), fmt::format("Point of Regard {} X [px]", word)});
  p.y = c.FindAny({fmt::format("{} POR Y [px]", eye), fmt::format("Point of Regard {} Y [px]", word)});
  p.event = c.FindAny({fmt::format("{} Event Info", eye), fmt::format("Category {}", word)});
  if (!p.x || !p.y) return {};
  return p;
}

}  // namespace

GazeRecording ReadSmiText(const fs::path& path, const GazeReadOptions& options) {
  const std::string file = path.string();
  const auto lines = text::ReadLines(path);
  GazeRecording rec;
  rec.format = GazeFormat::kSmiText;
  rec.source = path;
  rec.clock.name = "smi";
  rec.clock.origin = "SMI iView clock (s; converted from the export's microsecond 'Time' column)";

  std::size_t line = 0;
  std::optional<FrameSize> header_size;
  double header_rate_hz = 0;
  for (; line < lines.size() && lines[line].rfind("##", 0) == 0; ++line) {
    const std::string_view body = TrimView(std::string_view(lines[line]).substr(2));
    const auto colon = body.find(':');
    if (colon == std::string_view::npos) continue;
    const std::string key(TrimView(body.substr(0, colon)));
    std::vector<double> nums;
    for (const auto& tok : text::SplitFields(body.substr(colon + 1), '\t')) {
      for (const auto& t2 : text::SplitFields(tok, ' ')) {
        if (auto v = text::ParseDouble(t2)) nums.push_back(*v);
      }
    }
    if (key == "Sample Rate" && nums.size() == 1 && nums[0] > 0) header_rate_hz = nums[0];
    if (key == "Calibration Area" && nums.size() == 2) {
      const auto w = input::ToIntegral<int>(nums[0]), h = input::ToIntegral<int>(nums[1]);
      if (!w || !h || *w <= 0 || *h <= 0 || *w != nums[0] || *h != nums[1])
        throw InputError::At(file, LineLabel(line), "'## Calibration Area: W H' with two whole pixel counts in 1..2147483647",
                             input::Quote(lines[line]));
      header_size = FrameSize{*w, *h};
    }
  }
  while (line < lines.size() && TrimView(lines[line]).empty()) ++line;
  if (line >= lines.size()) throw InputError::At(file, "", "a tab-separated column row after the ## header", "end of file");
  const std::size_t header_line = line;
  const text::ColumnIndex cols(text::SplitFields(lines[line], '\t'));
  const auto need = [&](std::initializer_list<std::string_view> names) {
    if (auto i = cols.FindAny(names)) return *i;
    throw InputError::At(file, LineLabel(header_line), fmt::format("a column '{}'", *names.begin()),
                         fmt::format("columns [{}]", cols.Joined()));
  };
  const auto c_type = need({"Type"});
  double time_scale = 1e-6;
  std::size_t c_time = 0;
  if (auto t = cols.Find("Time")) {
    c_time = *t;
  } else {
    c_time = need({"Time", "RecordingTime [ms]"});
    time_scale = 1e-3;
  }
  const auto c_conf = cols.Find("Pupil Confidence");

  std::vector<PorColumns> eyes;
  GazeEye eye_tag = GazeEye::kUnknown;
  const PorColumns left = FindPor(cols, 'L'), right = FindPor(cols, 'R'), both = FindPor(cols, 'B');
  switch (options.smi_eye) {
    case GazeEye::kLeft: if (left.x) eyes = {left}; eye_tag = GazeEye::kLeft; break;
    case GazeEye::kRight: if (right.x) eyes = {right}; eye_tag = GazeEye::kRight; break;
    default:
      eye_tag = GazeEye::kBinocular;
      if (both.x) eyes = {both};
      else if (left.x && right.x) eyes = {left, right};
      else if (left.x) { eyes = {left}; eye_tag = GazeEye::kLeft; }
      else if (right.x) { eyes = {right}; eye_tag = GazeEye::kRight; }
  }
  if (eyes.empty()) {
    throw InputError::At(file, LineLabel(header_line), "POR X/Y [px] columns for the requested eye (L, R or B)",
                         fmt::format("columns [{}]", cols.Joined()));
  }
  rec.frame_size = options.frame_size ? options.frame_size : header_size;
  if (!rec.frame_size) {
    throw InputError::At(file, "## header",
                         "the scene/stimulus size in pixels ('## Calibration Area: W H' or GazeReadOptions::frame_size)",
                         "neither");
  }
  std::size_t max_col = std::max(c_type, c_time);
  if (c_conf) max_col = std::max(max_col, *c_conf);
  for (const auto& e : eyes) max_col = std::max({max_col, *e.x, *e.y});

  std::vector<std::string> labels;
  std::size_t messages = 0, other = 0;
  for (++line; line < lines.size(); ++line) {
    if (TrimView(lines[line]).empty()) continue;
    const auto f = text::SplitFields(lines[line], '\t');
    if (f.size() <= c_type) throw InputError::At(file, LineLabel(line), "a Type column", fmt::format("{} fields", f.size()));
    const std::string type(TrimView(f[c_type]));
    if (type == "MSG") { ++messages; continue; }
    if (type != "SMP") { ++other; continue; }
    if (f.size() <= max_col) {
      throw InputError::At(file, LineLabel(line), fmt::format("at least {} fields in an SMP row", max_col + 1),
                           fmt::format("{} fields", f.size()));
    }
    const auto num = [&](std::size_t c) {
      const auto v = text::ParseDouble(f[c]);
      if (!v || !std::isfinite(*v)) {
        throw InputError::At(file, LineLabel(line), fmt::format("a number in column {}", input::Quote(cols.names()[c])),
                             input::Quote(f[c]));
      }
      return *v;
    };
    GazeSample g;
    g.time_s = num(c_time) * time_scale;
    Eigen::Vector2d px = Eigen::Vector2d::Zero();
    bool lost = false;
    for (const auto& e : eyes) {
      const Eigen::Vector2d p(num(*e.x), num(*e.y));
      // iView writes 0,0 while the eye is lost; an event column may say "Blink".
      if (p.x() == 0 && p.y() == 0) lost = true;
      if (e.event && *e.event < f.size() && TrimView(f[*e.event]) == "Blink") lost = true;
      px += p;
    }
    px /= static_cast<double>(eyes.size());
    g.position_norm = PixelsToNorm(px, *rec.frame_size);
    g.eye = eye_tag;
    const bool conf_ok = !c_conf || num(*c_conf) != 0;
    g.valid = conf_ok && !lost;
    g.confidence = g.valid ? 1.0 : 0.0;
    rec.samples.push_back(std::move(g));
    labels.push_back(LineLabel(line));
  }
  LogDebug("{}: {} MSG rows and {} rows of other types skipped", file, messages, other);
  if (rec.samples.empty()) throw InputError::At(file, "", "at least one SMP row", "none");
  rec.nominal_rate_hz = header_rate_hz;
  gaze_detail::Finalise(rec, std::move(labels), options);
  if (header_rate_hz > 0) {
    const double dt = gaze_detail::MedianIntervalS(rec.samples);
    if (dt > 0 && std::abs(1.0 / dt - header_rate_hz) > 0.1 * header_rate_hz) {
      rec.repair_log.push_back(fmt::format("header Sample Rate {} Hz but median interval gives {:.1f} Hz",
                                           header_rate_hz, 1.0 / dt));
    }
  }
  return rec;
}

}  // namespace handpose::io
