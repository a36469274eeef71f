// Multi-touch logs (thesis §4.2/§4.4): touch events and per-frame contact sets
// of a tablet, the device geometry that turns raw device coordinates into
// inches from the top-left corner of the screen as the user sees it, and the
// documented CSV touch log (docs/touch-formats.md). TUIO logs: tuio.hpp.
#pragma once

#include <cstdint>
#include <filesystem>
#include <limits>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace handpose::io {

// How the device was held relative to the frame its touch source reports in
// (raw frame: x right, y down from its top-left). kPortrait/kLandscape: the raw
// frame is the view (they differ only in the aspect check). The others assume
// the raw frame is the device's native portrait frame, home button at the bottom.
enum class ScreenOrientation {
  kPortrait,        // view = raw; height >= width
  kLandscape,       // view = raw; width >= height
  kLandscapeLeft,   // home button on the user's left (raw frame turned 90° clockwise)
  kLandscapeRight,  // home button on the user's right (turned 90° counter-clockwise)
  kUpsideDown,      // raw frame turned 180°
};
// Where the raw frame's (0, 0) lies; TUIO and iOS use kTopLeft.
enum class RawOrigin { kTopLeft, kBottomLeft };

// Screen geometry. Sizes are of the VIEW (the screen as the user sees it, the
// frame of all *_in outputs); the raw frame is the view rotated back by
// `orientation`.
struct DeviceGeometry {
  std::string model = "iPad 2";
  double width_in = 1024.0 / 132.0;  // 7.758 in
  double height_in = 768.0 / 132.0;  // 5.818 in
  int width_px = 1024;               // 0 when unknown (then "px" units are refused)
  int height_px = 768;
  double ppi = 132.0;
  ScreenOrientation orientation = ScreenOrientation::kLandscape;
  RawOrigin origin = RawOrigin::kTopLeft;

  static DeviceGeometry IPad2();  // 9.7" diagonal, 1024x768 px at 132 ppi, landscape
  // Raw-frame extents (swapped against the view for kLandscapeLeft/Right).
  double raw_width_in() const;
  double raw_height_in() const;
  int raw_width_px() const;
  int raw_height_px() const;
  double diagonal_in() const;
};

// Parses table `table` of a TOML document, e.g.
//   [device]
//   model = "iPad 2"            # the preset; any size key replaces its size
//   width_px = 1024             # size: width_px/height_px + ppi, or
//   height_px = 768             #   width_in/height_in, or diagonal_in + aspect ("4:3")
//   ppi = 132
//   orientation = "landscape"   # origin = "top-left" | "bottom-left"
// A missing table gives IPad2(). Throws ConfigError naming `source_name` and key.
DeviceGeometry ParseDeviceGeometry(std::string_view toml_text, std::string_view table = "device",
                                   std::string_view source_name = "<config>");
ScreenOrientation ParseScreenOrientation(std::string_view name);  // ConfigError if unknown
std::string_view ToString(ScreenOrientation orientation);

struct PointIn {
  double x_in = 0.0;
  double y_in = 0.0;
};
// Raw normalised [0,1]^2 (TUIO) -> view inches, and back.
PointIn NormalizedToInches(const DeviceGeometry& device, double u, double v);
std::pair<double, double> InchesToNormalized(const DeviceGeometry& device, PointIn p);
// Raw pixels -> view inches, and back; ConfigError when the pixel size is unknown.
PointIn PixelsToInches(const DeviceGeometry& device, double x_px, double y_px);
std::pair<double, double> InchesToPixels(const DeviceGeometry& device, PointIn p);

enum class TouchPhase { kBegin, kMove, kEnd };
std::string_view ToString(TouchPhase phase);  // "begin" | "move" | "end"

struct TouchEvent {
  double time_s = 0.0;
  int contact_id = 0;
  double x_in = 0.0;  // view inches from the top-left corner
  double y_in = 0.0;
  TouchPhase phase = TouchPhase::kMove;
};

struct TouchContact {
  int contact_id = 0;
  double x_in = 0.0;
  double y_in = 0.0;
};
// The contacts touching the screen at `time_s`, sorted by contact_id.
struct TouchFrame {
  double time_s = 0.0;
  std::vector<TouchContact> contacts;
};

// What a reader repaired or dropped instead of failing (keys and meaning in
// docs/touch-formats.md), with a note per repair (file and record).
class TouchRepairs {
 public:
  void Add(std::string_view key, std::string note);
  std::int64_t Count(std::string_view key) const;  // 0 when never added
  std::int64_t Total() const;
  const std::vector<std::pair<std::string, std::int64_t>>& counts() const { return counts_; }
  const std::vector<std::string>& notes() const { return notes_; }  // first 200 kept
  std::string Summary() const;  // "key=count, ..." or "none"

 private:
  std::vector<std::pair<std::string, std::int64_t>> counts_;
  std::vector<std::string> notes_;
};

struct TouchLog {
  std::vector<TouchEvent> events;  // sorted by time_s (stable)
  // One per recorded frame. TUIO: from the alive sets; CSV: FramesFromEvents.
  std::vector<TouchFrame> frames;
  DeviceGeometry device;
  std::filesystem::path source_file;
  // Unix time of time_s == 0 when the log carries absolute time (TUIO), else NaN.
  double epoch_unix_s = std::numeric_limits<double>::quiet_NaN();
  TouchRepairs repairs;
};

// The contact set after all events of each distinct event time; a contact is
// active on [begin, end), so a begin and end at the same time leave no trace.
std::vector<TouchFrame> FramesFromEvents(const std::vector<TouchEvent>& events);

// ---- CSV touch log: "time_s,contact_id,x,y,phase" (docs/touch-formats.md) ----
enum class TouchUnits { kPixels, kInches, kNormalized };
TouchUnits ParseTouchUnits(std::string_view name);  // "px" | "in" | "normalized"
std::string_view ToString(TouchUnits units);

struct TouchCsvReadOptions {
  // Units when the file has no "# units = ..." line; if both are set they must agree.
  std::optional<TouchUnits> units;
  // Positions up to this far outside the screen are clamped (counted); farther: error.
  double outside_tolerance_in = 0.1;
  bool strict = false;  // every repair becomes an InputError instead
};
TouchLog ReadTouchCsv(const std::filesystem::path& path, const DeviceGeometry& device,
                      const TouchCsvReadOptions& options = {});
// Writes log.events atomically, positions converted to `units`.
void WriteTouchCsv(const std::filesystem::path& path, const TouchLog& log,
                   TouchUnits units = TouchUnits::kInches);

}  // namespace handpose::io
