// The CSV touch log: reader with validation and counted repairs, and writer.
#include <fmt/format.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <map>
#include <string>

#include "handpose/core/atomic_file.hpp"
#include "handpose/core/error.hpp"
#include "handpose/touch/touch_log.hpp"
#include "handpose/core/input_limits.hpp"

namespace handpose::io {
namespace {

constexpr std::string_view kHeader = "time_s,contact_id,x,y,phase";

std::string_view Trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r')) s.remove_suffix(1);
  return s;
}

bool ParseDouble(std::string_view text, double* out) {
  const std::string s(Trim(text));
  if (s.empty()) return false;
  char* end = nullptr;
  errno = 0;
  *out = std::strtod(s.c_str(), &end);
  return end == s.c_str() + s.size() && errno != ERANGE;
}

bool ParseInt(std::string_view text, int* out) {
  const std::string s(Trim(text));
  if (s.empty()) return false;
  char* end = nullptr;
  errno = 0;
  const long v = std::strtol(s.c_str(), &end, 10);
  if (end != s.c_str() + s.size() || errno == ERANGE || v < std::numeric_limits<int>::min() ||
      v > std::numeric_limits<int>::max())
    return false;
  *out = static_cast<int>(v);
  return true;
}

bool IsIdentity(const DeviceGeometry& d) {
  return (d.orientation == ScreenOrientation::kPortrait ||
          d.orientation == ScreenOrientation::kLandscape) &&
         d.origin == RawOrigin::kTopLeft;
}

PointIn RawToView(const DeviceGeometry& d, TouchUnits units, double x, double y) {
  switch (units) {
    case TouchUnits::kPixels: return PixelsToInches(d, x, y);
    case TouchUnits::kNormalized: return NormalizedToInches(d, x, y);
    case TouchUnits::kInches:
      if (IsIdentity(d)) return {x, y};  // exact round trip in the common case
      return NormalizedToInches(d, x / d.raw_width_in(), y / d.raw_height_in());
  }
  return {x, y};
}

std::pair<double, double> ViewToRaw(const DeviceGeometry& d, TouchUnits units, PointIn p) {
  switch (units) {
    case TouchUnits::kPixels: return InchesToPixels(d, p);
    case TouchUnits::kNormalized: return InchesToNormalized(d, p);
    case TouchUnits::kInches: {
      if (IsIdentity(d)) return {p.x_in, p.y_in};
      const auto [u, v] = InchesToNormalized(d, p);
      return {u * d.raw_width_in(), v * d.raw_height_in()};
    }
  }
  return {p.x_in, p.y_in};
}

struct Active {
  std::size_t last_event = 0;  // index into events
};

}  // namespace

TouchUnits ParseTouchUnits(std::string_view name) {
  if (name == "px") return TouchUnits::kPixels;
  if (name == "in") return TouchUnits::kInches;
  if (name == "normalized") return TouchUnits::kNormalized;
  throw ConfigError(
      fmt::format("touch units: expected \"px\", \"in\" or \"normalized\", got \"{}\"", name));
}

std::string_view ToString(TouchUnits units) {
  switch (units) {
    case TouchUnits::kPixels: return "px";
    case TouchUnits::kInches: return "in";
    case TouchUnits::kNormalized: return "normalized";
  }
  return "?";
}

TouchLog ReadTouchCsv(const std::filesystem::path& path, const DeviceGeometry& device,
                      const TouchCsvReadOptions& options) {
  const std::string file = path.string();
  const std::string text = ReadFile(path);
  TouchLog log;
  log.device = device;
  log.source_file = path;

  std::optional<TouchUnits> file_units;
  int units_line = 0;
  bool have_header = false;
  TouchUnits units = TouchUnits::kInches;
  std::map<int, Active> active;
  double last_time = -std::numeric_limits<double>::infinity();
  int last_time_line = 0;

  auto repair = [&](const std::string& key, const std::string& record, const std::string& what) {
    if (options.strict)
      throw InputError::At(file, record, "a well-formed touch sequence (strict mode)", what);
    log.repairs.Add(key, fmt::format("{}: {}: {}", file, record, what));
  };

  std::size_t pos = 0;
  int line_no = 0;
  while (pos < text.size()) {
    std::size_t nl = text.find('\n', pos);
    if (nl == std::string::npos) nl = text.size();
    const std::string_view line = Trim(std::string_view(text).substr(pos, nl - pos));
    pos = nl + 1;
    ++line_no;
    const std::string record = fmt::format("line {}", line_no);
    if (line.empty()) continue;
    if (line.front() == '#') {
      std::string_view body = Trim(line.substr(1));
      const auto eq = body.find('=');
      if (eq != std::string_view::npos && Trim(body.substr(0, eq)) == "units") {
        if (have_header)
          throw InputError::At(file, record, "the \"# units\" line before the header",
                               input::Quote(line));
        const std::string value(Trim(body.substr(eq + 1)));
        try {
          file_units = ParseTouchUnits(value);
        } catch (const ConfigError&) {
          throw InputError::At(file, record, "units px, in or normalized",
                               input::Quote(value));
        }
        units_line = line_no;
      }
      continue;
    }
    if (!have_header) {
      std::string compact;
      for (char c : line)
        if (c != ' ' && c != '\t') compact += c;
      if (compact != kHeader)
        throw InputError::At(file, record + " (header)", fmt::format("columns {}", kHeader),
                             input::Quote(line));
      have_header = true;
      if (file_units && options.units && *file_units != *options.units)
        throw InputError::At(file, fmt::format("line {}", units_line),
                             fmt::format("units \"{}\" as configured", ToString(*options.units)),
                             fmt::format("\"{}\"", ToString(*file_units)));
      if (!file_units && !options.units)
        throw InputError::At(file, "header",
                             "a \"# units = px|in|normalized\" line or units in the config",
                             "no units");
      units = file_units ? *file_units : *options.units;
      if (units == TouchUnits::kPixels && (device.width_px <= 0 || device.height_px <= 0))
        throw ConfigError(fmt::format("{}: units are px but device \"{}\" has no pixel size",
                                      file, device.model));
      continue;
    }

    // Data row.
    std::vector<std::string_view> f;
    std::size_t start = 0;
    for (;;) {
      const auto comma = line.find(',', start);
      f.push_back(line.substr(start, comma == std::string_view::npos ? line.npos : comma - start));
      if (comma == std::string_view::npos) break;
      start = comma + 1;
    }
    if (f.size() != 5)
      throw InputError::At(file, record, "5 fields time_s,contact_id,x,y,phase",
                           fmt::format("{} fields: {}", f.size(), input::Quote(line)));
    double t = 0.0, x = 0.0, y = 0.0;
    int id = 0;
    if (!ParseDouble(f[0], &t) || !std::isfinite(t))
      throw InputError::At(file, record + " time_s", "a finite number",
                           input::Quote(Trim(f[0])));
    if (!ParseInt(f[1], &id))
      throw InputError::At(file, record + " contact_id", "an integer",
                           input::Quote(Trim(f[1])));
    if (!ParseDouble(f[2], &x) || !std::isfinite(x))
      throw InputError::At(file, record + " x", "a finite number",
                           input::Quote(Trim(f[2])));
    if (!ParseDouble(f[3], &y) || !std::isfinite(y))
      throw InputError::At(file, record + " y", "a finite number",
                           input::Quote(Trim(f[3])));
    const std::string_view phase_text = Trim(f[4]);
    TouchPhase phase;
    if (phase_text == "begin") {
      phase = TouchPhase::kBegin;
    } else if (phase_text == "move") {
      phase = TouchPhase::kMove;
    } else if (phase_text == "end") {
      phase = TouchPhase::kEnd;
    } else {
      throw InputError::At(file, record + " phase", "begin, move or end",
                           input::Quote(phase_text));
    }
    if (t < last_time)
      throw InputError::At(file, record + " time_s",
                           fmt::format("time_s >= {} (line {}); times must not go backwards",
                                       last_time, last_time_line),
                           fmt::format("{}", t));
    last_time = t;
    last_time_line = line_no;

    PointIn p = RawToView(device, units, x, y);
    const double tol = options.outside_tolerance_in;
    const double dx = std::max({0.0, -p.x_in, p.x_in - device.width_in});
    const double dy = std::max({0.0, -p.y_in, p.y_in - device.height_in});
    if (dx > 0.0 || dy > 0.0) {
      const std::string what = fmt::format(
          "position ({:.4f}, {:.4f}) in lies outside the {:.3f} x {:.3f} in screen", p.x_in,
          p.y_in, device.width_in, device.height_in);
      if (dx > tol || dy > tol)
        throw InputError::At(file, record,
                             fmt::format("a position on the screen (tolerance {} in)", tol), what);
      repair("csv.position_clamped", record, what + "; clamped");
      p.x_in = std::clamp(p.x_in, 0.0, device.width_in);
      p.y_in = std::clamp(p.y_in, 0.0, device.height_in);
    }
    TouchEvent e{t, id, p.x_in, p.y_in, phase};

    auto it = active.find(id);
    // Frames hold every active contact, so their number is bounded to keep the
    // frame list proportional to the file.
    if (it == active.end() && phase != TouchPhase::kEnd &&
        active.size() >= static_cast<std::size_t>(input::kMaxConcurrentContacts))
      throw InputError::At(file, record,
                           fmt::format("at most {} contacts active at once (docs/touch-formats.md)",
                                       input::kMaxConcurrentContacts),
                           fmt::format("contact {} beginning while {} are active", id, active.size()));
    if (phase == TouchPhase::kBegin) {
      if (it != active.end()) {
        repair("csv.reused_id_closed", record,
               fmt::format("begin of contact {} which is still active; the old contact is ended "
                           "at {}",
                           id, t));
        const TouchEvent& old = log.events[it->second.last_event];
        log.events.push_back(TouchEvent{t, id, old.x_in, old.y_in, TouchPhase::kEnd});
        active.erase(it);
      }
      log.events.push_back(e);
      active[id] = Active{log.events.size() - 1};
    } else if (phase == TouchPhase::kMove) {
      if (it == active.end()) {
        repair("csv.move_without_begin", record,
               fmt::format("move of contact {} without a begin; taken as its begin", id));
        e.phase = TouchPhase::kBegin;
        log.events.push_back(e);
        active[id] = Active{log.events.size() - 1};
      } else if (log.events[it->second.last_event].time_s == t) {
        repair("csv.duplicate_time_merged", record,
               fmt::format("second row of contact {} at time {}; its position replaces the "
                           "earlier one",
                           id, t));
        TouchEvent& prev = log.events[it->second.last_event];
        prev.x_in = e.x_in;
        prev.y_in = e.y_in;
      } else {
        log.events.push_back(e);
        it->second.last_event = log.events.size() - 1;
      }
    } else {
      if (it == active.end()) {
        repair("csv.end_without_begin", record,
               fmt::format("end of contact {} which is not active; dropped", id));
        continue;
      }
      TouchEvent& prev = log.events[it->second.last_event];
      if (prev.time_s == t && prev.phase == TouchPhase::kMove) {
        repair("csv.duplicate_time_merged", record,
               fmt::format("end of contact {} at the time of its last move; the move is dropped",
                           id));
        prev = e;  // the move is the last event of this contact, so it is safe to replace
      } else {
        log.events.push_back(e);
      }
      active.erase(it);
    }
  }
  if (!have_header)
    throw InputError::At(file, "header", fmt::format("a header line \"{}\"", kHeader),
                         text.empty() ? "an empty file" : "only comments or blank lines");
  for (const auto& [id, a] : active) {
    const TouchEvent& last = log.events[a.last_event];
    repair("csv.missing_end_closed", "end of file",
           fmt::format("contact {} has no end; ended at the last time {}", id, last_time));
    log.events.push_back(TouchEvent{last_time, id, last.x_in, last.y_in, TouchPhase::kEnd});
  }
  log.frames = FramesFromEvents(log.events);
  return log;
}

void WriteTouchCsv(const std::filesystem::path& path, const TouchLog& log, TouchUnits units) {
  const DeviceGeometry& d = log.device;
  std::string out;
  out += "# handpose touch log (docs/touch-formats.md)\n";
  out += fmt::format("# units = {}\n", ToString(units));
  out += fmt::format("# device = {}: {:.4f} x {:.4f} in, {} x {} px, {} ppi, {}\n", d.model,
                     d.width_in, d.height_in, d.width_px, d.height_px, d.ppi,
                     ToString(d.orientation));
  out += kHeader;
  out += '\n';
  double last_t = -std::numeric_limits<double>::infinity();
  for (const TouchEvent& e : log.events) {
    if (!std::isfinite(e.time_s) || !std::isfinite(e.x_in) || !std::isfinite(e.y_in))
      throw InputError::At(path.string(), fmt::format("event at time {}", e.time_s),
                           "finite time and position", "NaN or infinity");
    if (e.time_s < last_t)
      throw InputError::At(path.string(), fmt::format("event at time {}", e.time_s),
                           "events sorted by time", fmt::format("after time {}", last_t));
    last_t = e.time_s;
    const auto [x, y] = ViewToRaw(d, units, PointIn{e.x_in, e.y_in});
    // "{}" prints the shortest text that reads back to the same double.
    out += fmt::format("{},{},{},{},{}\n", e.time_s, e.contact_id, x, y, ToString(e.phase));
  }
  WriteFileAtomic(path, out);
}

}  // namespace handpose::io
