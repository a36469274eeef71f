// Device geometry, coordinate conversion, the frame view and the CSV touch log.
#include "handpose/touch/touch_log.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "handpose/core/error.hpp"
#include "testing/testing.hpp"

namespace handpose::io {
namespace {
namespace HANDPOSE_TEST_FILE_ID {

using ::handpose::testing::TempDir;
using ::handpose::testing::WriteText;

// Expects `fn` to throw E whose message contains every one of `parts`.
template <typename E, typename Fn>
void ExpectThrowWith(Fn fn, std::initializer_list<std::string> parts) {
  try {
    fn();
    ADD_FAILURE() << "no exception";
  } catch (const E& e) {
    const std::string what = e.what();
    for (const std::string& p : parts)
      EXPECT_NE(what.find(p), std::string::npos) << "'" << p << "' not in: " << what;
  }
}

TEST(DeviceGeometry, IPad2DefaultsMatchThePublishedSpec) {
  const DeviceGeometry g = DeviceGeometry::IPad2();
  // 1024 x 768 px at 132 ppi (Apple's iPad 2 spec) -> 7.758 x 5.818 in, 9.7" diagonal.
  EXPECT_NEAR(g.width_in, 7.758, 1e-3);
  EXPECT_NEAR(g.height_in, 5.818, 1e-3);
  EXPECT_NEAR(g.diagonal_in(), 9.7, 0.01);
  EXPECT_EQ(g.orientation, ScreenOrientation::kLandscape);
}

TEST(DeviceGeometry, ParsesPixelsDiagonalAndInchForms) {
  const DeviceGeometry px = ParseDeviceGeometry(
      "[device]\nmodel = \"tablet\"\nwidth_px = 1024\nheight_px = 768\nppi = 132\n"
      "orientation = \"landscape\"\n");
  EXPECT_NEAR(px.width_in, 1024.0 / 132.0, 1e-12);
  EXPECT_NEAR(px.height_in, 768.0 / 132.0, 1e-12);

  const DeviceGeometry diag = ParseDeviceGeometry(
      "[device]\nmodel = \"x\"\ndiagonal_in = 10.0\naspect = \"4:3\"\nwidth_px = 2000\n"
      "height_px = 1500\n");
  // 3-4-5 triangle: a 10" 4:3 screen is 8 x 6 in.
  EXPECT_NEAR(diag.width_in, 8.0, 1e-12);
  EXPECT_NEAR(diag.height_in, 6.0, 1e-12);
  EXPECT_NEAR(diag.ppi, 250.0, 1e-9);

  const DeviceGeometry portrait = ParseDeviceGeometry(
      "[device]\nmodel = \"iPad 2\"\nwidth_in = 5.818\nheight_in = 7.758\n"
      "orientation = \"portrait\"\n");
  EXPECT_EQ(portrait.orientation, ScreenOrientation::kPortrait);
  EXPECT_EQ(portrait.width_px, 0);  // px were not given and ppi neither
  EXPECT_THROW(PixelsToInches(portrait, 1.0, 1.0), ConfigError);

  const DeviceGeometry preset = ParseDeviceGeometry("[device]\nmodel = \"iPad 2\"\n");
  EXPECT_EQ(preset.width_px, 1024);
  EXPECT_EQ(ParseDeviceGeometry("[other]\nx = 1\n").model, "iPad 2");  // table absent
}

TEST(DeviceGeometry, RejectsBadConfigsWithTheKey) {
  ExpectThrowWith<ConfigError>(
      [] { ParseDeviceGeometry("[device]\nwidth_pix = 3\n", "device", "rig.toml"); },
      {"rig.toml", "width_pix", "unknown key"});
  ExpectThrowWith<ConfigError>(
      [] { ParseDeviceGeometry("[device]\norientation = \"sideways\"\n", "device", "rig.toml"); },
      {"rig.toml", "orientation", "sideways"});
  ExpectThrowWith<ConfigError>(
      [] { ParseDeviceGeometry("[device]\nwidth_px = 1024\nheight_px = 768\nppi = 100\n"
                               "width_in = 7.758\nheight_in = 5.818\n"); },
      {"inconsistent"});
  ExpectThrowWith<ConfigError>([] { ParseDeviceGeometry("[device]\nmodel = \"Surface\"\n"); },
                               {"Surface", "not known"});
  ExpectThrowWith<ConfigError>([] { ParseDeviceGeometry("[device]\nwidth_in = 3.0\n"); },
                               {"width_in and height_in"});
  ExpectThrowWith<ConfigError>(
      [] { ParseDeviceGeometry("[device]\norientation = \"portrait\"\n"); },  // 1024x768 view
      {"portrait", "does not fit"});
  ExpectThrowWith<ConfigError>([] { ParseDeviceGeometry("[device]\nppi = -3\n"); }, {"ppi"});
  ExpectThrowWith<ConfigError>([] { ParseDeviceGeometry("[device\n"); }, {"<config>"});
}

// Each orientation checked on the four raw corners, worked out by hand from
// the definitions in docs/touch-formats.md.
TEST(DeviceGeometry, OrientationMapsRawCornersToViewCorners) {
  DeviceGeometry g;  // 7.758 x 5.818 in view
  const double w = g.width_in, h = g.height_in;
  struct Case {
    ScreenOrientation o;
    double u, v, x, y;
  };
  const Case cases[] = {
      {ScreenOrientation::kLandscape, 0.25, 0.75, 0.25 * w, 0.75 * h},
      {ScreenOrientation::kUpsideDown, 0.25, 0.75, 0.75 * w, 0.25 * h},
      // Home button left: the raw (portrait) top-left corner is the view's top-right.
      {ScreenOrientation::kLandscapeLeft, 0.0, 0.0, w, 0.0},
      {ScreenOrientation::kLandscapeLeft, 0.0, 1.0, 0.0, 0.0},
      {ScreenOrientation::kLandscapeLeft, 1.0, 1.0, 0.0, h},
      // Home button right: the raw top-left corner is the view's bottom-left.
      {ScreenOrientation::kLandscapeRight, 0.0, 0.0, 0.0, h},
      {ScreenOrientation::kLandscapeRight, 1.0, 0.0, 0.0, 0.0},
      {ScreenOrientation::kLandscapeRight, 1.0, 1.0, w, 0.0},
  };
  for (const Case& c : cases) {
    g.orientation = c.o;
    const PointIn p = NormalizedToInches(g, c.u, c.v);
    EXPECT_NEAR(p.x_in, c.x, 1e-12) << ToString(c.o) << " u=" << c.u << " v=" << c.v;
    EXPECT_NEAR(p.y_in, c.y, 1e-12) << ToString(c.o) << " u=" << c.u << " v=" << c.v;
    const auto [u, v] = InchesToNormalized(g, p);
    EXPECT_NEAR(u, c.u, 1e-12);
    EXPECT_NEAR(v, c.v, 1e-12);
  }
  g.orientation = ScreenOrientation::kLandscapeLeft;
  EXPECT_EQ(g.raw_width_px(), 768);  // the raw frame is the portrait panel
  EXPECT_NEAR(g.raw_height_in(), w, 1e-12);
  // 100 px right of the raw left edge, 0 px down: 100 px below the view's top-right.
  const PointIn p = PixelsToInches(g, 100.0, 0.0);
  EXPECT_NEAR(p.x_in, w, 1e-12);
  EXPECT_NEAR(p.y_in, 100.0 / 132.0, 1e-12);
  g.orientation = ScreenOrientation::kLandscape;
  g.origin = RawOrigin::kBottomLeft;
  EXPECT_NEAR(NormalizedToInches(g, 0.0, 0.0).y_in, h, 1e-12);
}

TEST(FramesFromEvents, ActiveContactsPerEventTime) {
  const std::vector<TouchEvent> events = {
      {0.0, 1, 1.0, 1.0, TouchPhase::kBegin}, {0.1, 2, 2.0, 2.0, TouchPhase::kBegin},
      {0.2, 1, 1.5, 1.0, TouchPhase::kMove},  {0.2, 2, 2.0, 2.0, TouchPhase::kEnd},
      {0.3, 1, 1.5, 1.0, TouchPhase::kEnd},
  };
  const std::vector<TouchFrame> f = FramesFromEvents(events);
  ASSERT_EQ(f.size(), 4u);
  EXPECT_EQ(f[0].contacts.size(), 1u);
  ASSERT_EQ(f[1].contacts.size(), 2u);
  EXPECT_EQ(f[1].contacts[1].contact_id, 2);
  ASSERT_EQ(f[2].contacts.size(), 1u);
  EXPECT_DOUBLE_EQ(f[2].contacts[0].x_in, 1.5);
  EXPECT_TRUE(f[3].contacts.empty());
}

TouchLog SyntheticLog() {
  TouchLog log;
  // Three fingers with overlapping lifetimes and an id reused after its end.
  log.events = {
      {0.000, 1, 1.25, 2.5, TouchPhase::kBegin},   {0.010, 1, 1.30, 2.45, TouchPhase::kMove},
      {0.010, 2, 3.1, 1.7, TouchPhase::kBegin},    {0.020, 3, 6.0, 4.9, TouchPhase::kBegin},
      {0.020, 2, 3.2, 1.8, TouchPhase::kMove},     {0.0333333333, 1, 1.35, 2.4, TouchPhase::kMove},
      {0.05, 2, 3.3, 1.9, TouchPhase::kEnd},       {0.06, 1, 1.4, 2.35, TouchPhase::kEnd},
      {0.07, 2, 0.001, 5.8, TouchPhase::kBegin},   {0.08, 3, 6.1, 4.8, TouchPhase::kEnd},
      {0.09, 2, 0.002, 5.7, TouchPhase::kEnd},
  };
  return log;
}

void ExpectSameEvents(const std::vector<TouchEvent>& a, const std::vector<TouchEvent>& b,
                      double tol_s, double tol_in) {
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    EXPECT_NEAR(a[i].time_s, b[i].time_s, tol_s) << i;
    EXPECT_EQ(a[i].contact_id, b[i].contact_id) << i;
    EXPECT_NEAR(a[i].x_in, b[i].x_in, tol_in) << i;
    EXPECT_NEAR(a[i].y_in, b[i].y_in, tol_in) << i;
    EXPECT_EQ(a[i].phase, b[i].phase) << i;
  }
}

TEST(TouchCsv, RoundTripsInEveryUnitAndOrientation) {
  TempDir dir;
  TouchLog log = SyntheticLog();
  for (ScreenOrientation o : {ScreenOrientation::kLandscape, ScreenOrientation::kLandscapeLeft,
                              ScreenOrientation::kLandscapeRight, ScreenOrientation::kUpsideDown}) {
    log.device.orientation = o;
    for (TouchUnits u : {TouchUnits::kInches, TouchUnits::kPixels, TouchUnits::kNormalized}) {
      const auto path = dir / "log.csv";
      WriteTouchCsv(path, log, u);
      const TouchLog back = ReadTouchCsv(path, log.device);
      SCOPED_TRACE(std::string(ToString(o)) + " " + std::string(ToString(u)));
      EXPECT_EQ(back.repairs.Total(), 0) << back.repairs.Summary();
      const double tol = (u == TouchUnits::kInches && o == ScreenOrientation::kLandscape) ? 0.0 : 1e-12;
      ExpectSameEvents(back.events, log.events, 0.0, tol);
      EXPECT_EQ(back.frames.size(), FramesFromEvents(log.events).size());
    }
  }
}

TEST(TouchCsv, UnitsComeFromTheFileOrTheOptions) {
  TempDir dir;
  WriteText(dir / "px.csv", "time_s,contact_id,x,y,phase\n0,1,132,264,begin\n1,1,132,264,end\n");
  ExpectThrowWith<InputError>([&] { ReadTouchCsv(dir / "px.csv", DeviceGeometry::IPad2()); },
                              {"px.csv", "units"});
  TouchCsvReadOptions opt;
  opt.units = TouchUnits::kPixels;
  const TouchLog log = ReadTouchCsv(dir / "px.csv", DeviceGeometry::IPad2(), opt);
  ASSERT_EQ(log.events.size(), 2u);
  EXPECT_DOUBLE_EQ(log.events[0].x_in, 1.0);  // 132 px at 132 ppi
  EXPECT_DOUBLE_EQ(log.events[0].y_in, 2.0);

  WriteText(dir / "in.csv", "# units = in\ntime_s,contact_id,x,y,phase\n0,1,1,1,begin\n");
  ExpectThrowWith<InputError>([&] { ReadTouchCsv(dir / "in.csv", DeviceGeometry::IPad2(), opt); },
                              {"in.csv", "line 1", "px"});
}

TEST(TouchCsv, MalformedInputsNameFileAndLine) {
  TempDir dir;
  const DeviceGeometry dev = DeviceGeometry::IPad2();
  auto expect = [&](const std::string& name, const std::string& body,
                    std::initializer_list<std::string> parts) {
    WriteText(dir / name, body);
    std::vector<std::string> all(parts);
    all.push_back(name);
    try {
      ReadTouchCsv(dir / name, dev);
      ADD_FAILURE() << name << ": no exception";
    } catch (const InputError& e) {
      for (const std::string& p : all)
        EXPECT_NE(std::string(e.what()).find(p), std::string::npos) << p << " | " << e.what();
    }
  };
  const std::string head = "# units = in\ntime_s,contact_id,x,y,phase\n";
  expect("empty.csv", "", {"empty file"});
  expect("nohead.csv", "# units = in\n0,1,1,1,begin\n", {"line 2", "header"});
  expect("badhead.csv", "# units = in\ntime,contact_id,x,y,phase\n", {"line 2", "time_s"});
  expect("nan.csv", head + "0,1,1,1,begin\n0.1,1,nan,1,move\n", {"line 4 x", "finite"});
  expect("text.csv", head + "0,one,1,1,begin\n", {"line 3 contact_id", "integer"});
  expect("fields.csv", head + "0,1,1,begin\n", {"line 3", "5 fields"});
  expect("phase.csv", head + "0,1,1,1,down\n", {"line 3 phase", "down"});
  expect("back.csv", head + "0.5,1,1,1,begin\n0.4,1,1,1,move\n",
         {"line 4 time_s", "backwards", "line 3"});
  expect("outside.csv", head + "0,1,9.5,1,begin\n", {"line 3", "outside"});
  expect("units.csv", "# units = mm\n", {"line 1", "mm"});
}

TEST(TouchCsv, RepairsAreCountedAndRefusedWhenStrict) {
  TempDir dir;
  const DeviceGeometry dev = DeviceGeometry::IPad2();
  const std::string body =
      "# units = in\ntime_s,contact_id,x,y,phase\n"
      "0.0,1,1.0,1.0,move\n"     // move before begin -> begin
      "0.1,1,1.1,1.0,move\n"
      "0.1,1,1.2,1.0,move\n"     // duplicate time -> replaces the previous position
      "0.2,1,2.0,2.0,begin\n"    // id 1 reused while active -> old contact ended at 0.2
      "0.3,2,7.8,1.0,begin\n"    // 0.04 in right of the screen -> clamped
      "0.4,3,1.0,1.0,end\n"      // end without begin -> dropped
      "0.5,1,2.1,2.0,move\n";    // contacts 1 and 2 never end -> closed at 0.5
  WriteText(dir / "r.csv", body);
  const TouchLog log = ReadTouchCsv(dir / "r.csv", dev);
  EXPECT_EQ(log.repairs.Count("csv.move_without_begin"), 1);
  EXPECT_EQ(log.repairs.Count("csv.duplicate_time_merged"), 1);
  EXPECT_EQ(log.repairs.Count("csv.reused_id_closed"), 1);
  EXPECT_EQ(log.repairs.Count("csv.position_clamped"), 1);
  EXPECT_EQ(log.repairs.Count("csv.end_without_begin"), 1);
  EXPECT_EQ(log.repairs.Count("csv.missing_end_closed"), 2);
  EXPECT_EQ(log.repairs.Total(), 7);
  const std::vector<TouchEvent> expected = {
      {0.0, 1, 1.0, 1.0, TouchPhase::kBegin}, {0.1, 1, 1.2, 1.0, TouchPhase::kMove},
      {0.2, 1, 1.2, 1.0, TouchPhase::kEnd},   {0.2, 1, 2.0, 2.0, TouchPhase::kBegin},
      {0.3, 2, dev.width_in, 1.0, TouchPhase::kBegin}, {0.5, 1, 2.1, 2.0, TouchPhase::kMove},
      {0.5, 1, 2.1, 2.0, TouchPhase::kEnd},   {0.5, 2, dev.width_in, 1.0, TouchPhase::kEnd},
  };
  ExpectSameEvents(log.events, expected, 0.0, 1e-12);
  EXPECT_NE(log.repairs.notes().front().find("line 3"), std::string::npos);

  TouchCsvReadOptions strict;
  strict.strict = true;
  ExpectThrowWith<InputError>([&] { ReadTouchCsv(dir / "r.csv", dev, strict); },
                              {"r.csv", "line 3", "strict"});
}

TEST(TouchCsv, MissingFileIsAnIoError) {
  TempDir dir;
  EXPECT_THROW(ReadTouchCsv(dir / "absent.csv", DeviceGeometry::IPad2()), IoError);
}

}  // namespace HANDPOSE_TEST_FILE_ID
}  // namespace
}  // namespace handpose::io
