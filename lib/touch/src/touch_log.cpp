// Device geometry, coordinate conversion, repair bookkeeping and the frame view
// of touch logs.
#include "handpose/core/config_keys.hpp"
#include "handpose/touch/touch_log.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <map>
#include <string>

#include <toml++/toml.h>

#include "handpose/core/error.hpp"

namespace handpose::io {
namespace {

std::string Lower(std::string_view s) {
  std::string out(s);
  for (char& c : out) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return out;
}

bool IsIPad2(std::string_view model) {
  const std::string m = Lower(model);
  return m == "ipad 2" || m == "ipad2";
}

// Positive finite number from a TOML node (integer or float), else ConfigError.
double Number(const toml::node& node, std::string_view source, std::string_view key) {
  double value = std::numeric_limits<double>::quiet_NaN();
  if (const auto* i = node.as_integer()) value = static_cast<double>(i->get());
  if (const auto* f = node.as_floating_point()) value = f->get();
  if (!std::isfinite(value) || value <= 0.0)
    throw ConfigError(fmt::format("{}: device.{}: expected a positive number", source, key));
  return value;
}

std::string String(const toml::node& node, std::string_view source, std::string_view key) {
  const auto* s = node.as_string();
  if (s == nullptr) throw ConfigError(fmt::format("{}: device.{}: expected a string", source, key));
  return s->get();
}

// "4:3", "16:10" or a plain ratio width/height.
double ParseAspect(const toml::node& node, std::string_view source) {
  if (node.is_string()) {
    const std::string text = node.as_string()->get();
    const auto colon = text.find(':');
    try {
      if (colon != std::string::npos) {
        const double w = std::stod(text.substr(0, colon));
        const double h = std::stod(text.substr(colon + 1));
        if (w > 0.0 && h > 0.0 && std::isfinite(w / h)) return w / h;
      }
    } catch (const std::exception&) {
    }
    throw ConfigError(fmt::format(
        "{}: device.aspect: expected \"W:H\" (e.g. \"4:3\") or a number, got \"{}\"", source, text));
  }
  return Number(node, source, "aspect");
}

bool Near(double a, double b, double rel) { return std::abs(a - b) <= rel * std::max(a, b); }

}  // namespace

DeviceGeometry DeviceGeometry::IPad2() { return DeviceGeometry{}; }

double DeviceGeometry::raw_width_in() const {
  const bool swap = orientation == ScreenOrientation::kLandscapeLeft ||
                    orientation == ScreenOrientation::kLandscapeRight;
  return swap ? height_in : width_in;
}
double DeviceGeometry::raw_height_in() const {
  const bool swap = orientation == ScreenOrientation::kLandscapeLeft ||
                    orientation == ScreenOrientation::kLandscapeRight;
  return swap ? width_in : height_in;
}
int DeviceGeometry::raw_width_px() const {
  const bool swap = orientation == ScreenOrientation::kLandscapeLeft ||
                    orientation == ScreenOrientation::kLandscapeRight;
  return swap ? height_px : width_px;
}
int DeviceGeometry::raw_height_px() const {
  const bool swap = orientation == ScreenOrientation::kLandscapeLeft ||
                    orientation == ScreenOrientation::kLandscapeRight;
  return swap ? width_px : height_px;
}
double DeviceGeometry::diagonal_in() const { return std::hypot(width_in, height_in); }

ScreenOrientation ParseScreenOrientation(std::string_view name) {
  const std::string n = Lower(name);
  if (n == "portrait") return ScreenOrientation::kPortrait;
  if (n == "landscape") return ScreenOrientation::kLandscape;
  if (n == "landscape-left") return ScreenOrientation::kLandscapeLeft;
  if (n == "landscape-right") return ScreenOrientation::kLandscapeRight;
  if (n == "upside-down") return ScreenOrientation::kUpsideDown;
  throw ConfigError(fmt::format(
      "orientation: expected portrait, landscape, landscape-left, landscape-right or "
      "upside-down, got \"{}\"",
      name));
}

std::string_view ToString(ScreenOrientation orientation) {
  switch (orientation) {
    case ScreenOrientation::kPortrait: return "portrait";
    case ScreenOrientation::kLandscape: return "landscape";
    case ScreenOrientation::kLandscapeLeft: return "landscape-left";
    case ScreenOrientation::kLandscapeRight: return "landscape-right";
    case ScreenOrientation::kUpsideDown: return "upside-down";
  }
  return "?";
}

DeviceGeometry ParseDeviceGeometry(std::string_view toml_text, std::string_view table,
                                   std::string_view source_name) {
  toml::table doc;
  try {
    doc = toml::parse(toml_text, source_name);
  } catch (const toml::parse_error& e) {
    throw ConfigError(fmt::format("{}: {} (line {})", source_name, e.description(),
                                  e.source().begin.line));
  }
  const toml::node* node = doc.get(table);
  if (node == nullptr) return DeviceGeometry::IPad2();
  const toml::table* t = node->as_table();
  if (t == nullptr)
    throw ConfigError(fmt::format("{}: [{}]: expected a table", source_name, table));

  RejectUnknownKeys(*t,
                    {"model", "width_in", "height_in", "width_px", "height_px", "ppi", "diagonal_in", "aspect",
                     "orientation", "origin"},
                    fmt::format("{}: [{}]", source_name, table));
  auto get = [&](const char* key) { return t->get(key); };

  DeviceGeometry g = DeviceGeometry::IPad2();
  if (const auto* m = get("model")) g.model = String(*m, source_name, "model");
  const bool preset = IsIPad2(g.model);
  const bool any_size = get("width_in") || get("height_in") || get("width_px") ||
                        get("height_px") || get("ppi") || get("diagonal_in") || get("aspect");
  if (!preset && !any_size)
    throw ConfigError(fmt::format(
        "{}: {}: model \"{}\" is not known; give width_in/height_in, diagonal_in + aspect, or "
        "width_px/height_px + ppi",
        source_name, table, g.model));

  if (any_size) {
    const bool has_in = get("width_in") || get("height_in");
    const bool has_diag = get("diagonal_in") || get("aspect");
    const bool has_px = get("width_px") || get("height_px");
    auto pair_missing = [&](const char* a, const char* b) {
      if ((get(a) == nullptr) != (get(b) == nullptr))
        throw ConfigError(fmt::format("{}: {}: {} and {} must be given together", source_name,
                                      table, a, b));
    };
    pair_missing("width_in", "height_in");
    pair_missing("diagonal_in", "aspect");
    pair_missing("width_px", "height_px");
    if (has_in && has_diag)
      throw ConfigError(fmt::format(
          "{}: {}: give either width_in/height_in or diagonal_in/aspect, not both", source_name,
          table));
    double w_in = 0.0, h_in = 0.0;
    if (has_in) {
      w_in = Number(*get("width_in"), source_name, "width_in");
      h_in = Number(*get("height_in"), source_name, "height_in");
    } else if (has_diag) {
      const double d = Number(*get("diagonal_in"), source_name, "diagonal_in");
      const double a = ParseAspect(*get("aspect"), source_name);
      h_in = d / std::sqrt(1.0 + a * a);
      w_in = a * h_in;
    }
    int w_px = 0, h_px = 0;
    if (has_px) {
      const double w = Number(*get("width_px"), source_name, "width_px");
      const double h = Number(*get("height_px"), source_name, "height_px");
      if (w != std::floor(w) || h != std::floor(h) || w > 1e6 || h > 1e6)
        throw ConfigError(fmt::format("{}: {}: width_px/height_px must be whole pixel counts",
                                      source_name, table));
      w_px = static_cast<int>(w);
      h_px = static_cast<int>(h);
    }
    double ppi = 0.0;
    if (const auto* p = get("ppi")) ppi = Number(*p, source_name, "ppi");
    if (w_in == 0.0) {
      if (!has_px || ppi == 0.0)
        throw ConfigError(fmt::format(
            "{}: {}: the screen size is unknown: give width_in/height_in, diagonal_in + aspect, "
            "or width_px/height_px + ppi",
            source_name, table));
      w_in = w_px / ppi;
      h_in = h_px / ppi;
    } else if (has_px && ppi == 0.0) {
      ppi = w_px / w_in;
    } else if (!has_px && ppi > 0.0) {
      w_px = static_cast<int>(std::lround(w_in * ppi));
      h_px = static_cast<int>(std::lround(h_in * ppi));
    }
    if (has_px && ppi > 0.0 && (!Near(w_px / ppi, w_in, 0.01) || !Near(h_px / ppi, h_in, 0.01)))
      throw ConfigError(fmt::format(
          "{}: {}: inconsistent size: {}x{} px at {} ppi is {:.3f}x{:.3f} in, but the inch size "
          "is {:.3f}x{:.3f} in",
          source_name, table, w_px, h_px, ppi, w_px / ppi, h_px / ppi, w_in, h_in));
    g.width_in = w_in;
    g.height_in = h_in;
    g.width_px = w_px;
    g.height_px = h_px;
    g.ppi = ppi;
  }
  if (const auto* o = get("orientation")) {
    try {
      g.orientation = ParseScreenOrientation(String(*o, source_name, "orientation"));
    } catch (const ConfigError& e) {
      throw ConfigError(fmt::format("{}: {}.{}", source_name, table, e.what()));
    }
  }
  if (const auto* o = get("origin")) {
    const std::string s = Lower(String(*o, source_name, "origin"));
    if (s == "top-left") {
      g.origin = RawOrigin::kTopLeft;
    } else if (s == "bottom-left") {
      g.origin = RawOrigin::kBottomLeft;
    } else {
      throw ConfigError(fmt::format(
          "{}: {}.origin: expected \"top-left\" or \"bottom-left\", got \"{}\"", source_name,
          table, s));
    }
  }
  const bool wide = g.width_in >= g.height_in;
  const bool needs_wide = g.orientation == ScreenOrientation::kLandscape ||
                          g.orientation == ScreenOrientation::kLandscapeLeft ||
                          g.orientation == ScreenOrientation::kLandscapeRight;
  if ((needs_wide && !wide) ||
      (g.orientation == ScreenOrientation::kPortrait && g.width_in > g.height_in))
    throw ConfigError(fmt::format(
        "{}: {}: orientation \"{}\" does not fit a {:.3f} x {:.3f} in screen (width and height "
        "are of the screen as the user sees it)",
        source_name, table, ToString(g.orientation), g.width_in, g.height_in));
  return g;
}

PointIn NormalizedToInches(const DeviceGeometry& device, double u, double v) {
  if (device.origin == RawOrigin::kBottomLeft) v = 1.0 - v;
  double xn = u, yn = v;
  switch (device.orientation) {
    case ScreenOrientation::kPortrait:
    case ScreenOrientation::kLandscape: break;
    case ScreenOrientation::kUpsideDown: xn = 1.0 - u; yn = 1.0 - v; break;
    case ScreenOrientation::kLandscapeLeft: xn = 1.0 - v; yn = u; break;
    case ScreenOrientation::kLandscapeRight: xn = v; yn = 1.0 - u; break;
  }
  return {xn * device.width_in, yn * device.height_in};
}

std::pair<double, double> InchesToNormalized(const DeviceGeometry& device, PointIn p) {
  const double xn = p.x_in / device.width_in;
  const double yn = p.y_in / device.height_in;
  double u = xn, v = yn;
  switch (device.orientation) {
    case ScreenOrientation::kPortrait:
    case ScreenOrientation::kLandscape: break;
    case ScreenOrientation::kUpsideDown: u = 1.0 - xn; v = 1.0 - yn; break;
    case ScreenOrientation::kLandscapeLeft: u = yn; v = 1.0 - xn; break;
    case ScreenOrientation::kLandscapeRight: u = 1.0 - yn; v = xn; break;
  }
  if (device.origin == RawOrigin::kBottomLeft) v = 1.0 - v;
  return {u, v};
}

PointIn PixelsToInches(const DeviceGeometry& device, double x_px, double y_px) {
  if (device.width_px <= 0 || device.height_px <= 0)
    throw ConfigError(fmt::format("device \"{}\": the pixel size is unknown, cannot convert px",
                                  device.model));
  return NormalizedToInches(device, x_px / device.raw_width_px(), y_px / device.raw_height_px());
}

std::pair<double, double> InchesToPixels(const DeviceGeometry& device, PointIn p) {
  if (device.width_px <= 0 || device.height_px <= 0)
    throw ConfigError(fmt::format("device \"{}\": the pixel size is unknown, cannot convert px",
                                  device.model));
  const auto [u, v] = InchesToNormalized(device, p);
  return {u * device.raw_width_px(), v * device.raw_height_px()};
}

std::string_view ToString(TouchPhase phase) {
  switch (phase) {
    case TouchPhase::kBegin: return "begin";
    case TouchPhase::kMove: return "move";
    case TouchPhase::kEnd: return "end";
  }
  return "?";
}

void TouchRepairs::Add(std::string_view key, std::string note) {
  auto it = std::find_if(counts_.begin(), counts_.end(),
                         [&](const auto& kv) { return kv.first == key; });
  if (it == counts_.end()) {
    counts_.emplace_back(std::string(key), 1);
  } else {
    ++it->second;
  }
  if (notes_.size() < 200) notes_.push_back(std::move(note));
}

std::int64_t TouchRepairs::Count(std::string_view key) const {
  for (const auto& [k, n] : counts_)
    if (k == key) return n;
  return 0;
}

std::int64_t TouchRepairs::Total() const {
  std::int64_t total = 0;
  for (const auto& kv : counts_) total += kv.second;
  return total;
}

std::string TouchRepairs::Summary() const {
  if (counts_.empty()) return "none";
  std::string out;
  for (const auto& [k, n] : counts_) out += fmt::format("{}{}={}", out.empty() ? "" : ", ", k, n);
  return out;
}

std::vector<TouchFrame> FramesFromEvents(const std::vector<TouchEvent>& events) {
  std::vector<TouchFrame> frames;
  std::map<int, TouchContact> active;
  for (std::size_t i = 0; i < events.size();) {
    const double t = events[i].time_s;
    for (; i < events.size() && events[i].time_s == t; ++i) {
      const TouchEvent& e = events[i];
      if (e.phase == TouchPhase::kEnd) {
        active.erase(e.contact_id);
      } else {
        active[e.contact_id] = TouchContact{e.contact_id, e.x_in, e.y_in};
      }
    }
    TouchFrame frame{t, {}};
    frame.contacts.reserve(active.size());
    for (const auto& kv : active) frame.contacts.push_back(kv.second);
    frames.push_back(std::move(frame));
  }
  return frames;
}

}  // namespace handpose::io
