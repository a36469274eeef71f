// Gaze CSV with a caller-supplied column mapping (GazeCsvMapping).
#include <fmt/format.h>

#include <cmath>

#include "gaze_internal.hpp"
#include "handpose/core/text_fields.hpp"
#include "handpose/core/error.hpp"
#include "handpose/eyetracking/gaze.hpp"
#include "handpose/core/input_limits.hpp"

namespace handpose::io {

namespace fs = std::filesystem;
using text::LineLabel;

GazeRecording ReadGazeCsv(const fs::path& path, const GazeCsvMapping& m, const GazeReadOptions& options) {
  const std::string file = path.string();
  const auto lines = text::ReadLines(path);
  if (lines.empty() || text::TrimView(lines[0]).empty()) {
    throw InputError::At(file, "line 1", "a header row", "an empty file");
  }
  const text::ColumnIndex cols(text::SplitFields(lines[0], m.delimiter));
  const auto need = [&](const std::string& name, const char* role) {
    if (auto i = cols.Find(name)) return *i;
    throw InputError::At(file, "line 1 (header)", fmt::format("the {} column {}", role, input::Quote(name)),
                         fmt::format("columns [{}]", cols.Joined()));
  };
  const std::size_t c_t = need(m.time_column, "time");
  const std::size_t c_x = need(m.x_column, "x");
  const std::size_t c_y = need(m.y_column, "y");
  std::optional<std::size_t> c_conf, c_valid;
  if (!m.confidence_column.empty()) c_conf = need(m.confidence_column, "confidence");
  if (!m.valid_column.empty()) c_valid = need(m.valid_column, "valid");

  GazeRecording rec;
  rec.format = GazeFormat::kGenericCsv;
  rec.source = path;
  rec.clock.name = m.time_column;
  rec.clock.origin = fmt::format("column '{}' of {} (scaled by {} to s)", m.time_column, file, m.time_scale_to_s);
  // Pixels are normalised by the frame the tracker recorded them in; when the recording's video
  // says otherwise the two disagree about what a pixel is, and guessing would misplace the gaze.
  if (m.position_in_pixels && options.frame_size && m.frame_size &&
      (options.frame_size->width_px != m.frame_size->width_px || options.frame_size->height_px != m.frame_size->height_px)) {
    throw ConfigError(fmt::format("{}: the column mapping's frame size {}x{} px differs from the video's {}x{} px; "
                                  "convert the gaze to the video's pixels or give normalised positions",
                                  file, m.frame_size->width_px, m.frame_size->height_px, options.frame_size->width_px,
                                  options.frame_size->height_px));
  }
  rec.frame_size = options.frame_size ? options.frame_size : m.frame_size;
  if (m.position_in_pixels && !rec.frame_size) {
    throw ConfigError(fmt::format("{}: pixel positions need a frame size (frame_width_px/frame_height_px)", file));
  }
  std::vector<std::string> labels;
  for (std::size_t line = 1; line < lines.size(); ++line) {
    if (text::TrimView(lines[line]).empty()) continue;
    const auto f = text::SplitFields(lines[line], m.delimiter);
    if (f.size() != cols.names().size()) {
      throw InputError::At(file, LineLabel(line), fmt::format("{} fields as in the header", cols.names().size()),
                           fmt::format("{} fields", f.size()));
    }
    const auto num = [&](std::size_t c) {
      const auto v = text::ParseDouble(f[c]);
      if (!v || !std::isfinite(*v)) {
        throw InputError::At(file, LineLabel(line), fmt::format("a finite number in column {}", input::Quote(cols.names()[c])),
                             input::Quote(f[c]));
      }
      return *v;
    };
    GazeSample g;
    g.time_s = num(c_t) * m.time_scale_to_s;
    // An empty x or y cell means "no gaze", which is a sample, not an error.
    const bool empty_pos = text::TrimView(f[c_x]).empty() || text::TrimView(f[c_y]).empty();
    if (!empty_pos) {
      Eigen::Vector2d p(num(c_x), num(c_y));
      if (m.position_in_pixels) {
        if (m.y_up) p.y() = rec.frame_size->height_px - p.y();
        p = PixelsToNorm(p, *rec.frame_size);
      } else if (m.y_up) {
        p.y() = 1.0 - p.y();
      }
      g.position_norm = p;
    }
    g.confidence = 1.0;
    if (c_conf) {
      g.confidence = num(*c_conf);
      if (g.confidence < 0 || g.confidence > 1) {
        throw InputError::At(file, LineLabel(line), "a confidence in [0, 1]", f[*c_conf]);
      }
    }
    g.valid = !empty_pos && g.confidence > 0 && (!c_valid || num(*c_valid) != 0);
    if (!g.valid && !c_conf) g.confidence = 0;
    rec.samples.push_back(std::move(g));
    labels.push_back(LineLabel(line));
  }
  gaze_detail::Finalise(rec, std::move(labels), options);
  return rec;
}

}  // namespace handpose::io
