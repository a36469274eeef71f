// Every gaze reader is reachable from a recording.toml (docs/grasp-recordings.md): the
// real Tobii Pro Glasses 2 and SMI exports in ../shared/fixtures, and a generic CSV through
// its gaze descriptor. References: Debian's python3 parsing the raw fixture files, and
// closed-form values for the CSV the test writes.
#include <gtest/gtest.h>

#include <cmath>
#include <sstream>

#include <fmt/format.h>

#include "handpose/core/error.hpp"
#include "handpose/gaze/recording.hpp"
#include "handpose/gaze/video.hpp"
#include "testing/testing.hpp"

namespace handpose::gaze {
namespace {
namespace HANDPOSE_TEST_FILE_ID {
namespace fs = std::filesystem;

void WriteVideo(const fs::path& path, int width, int height, int frames, double fps) {
  std::vector<Image> v;
  for (int k = 0; k < frames; ++k) {
    Image f = Image::Zeros(width, height, 3);
    for (auto& b : f.data) b = static_cast<std::uint8_t>(40 + (k % 100));
    v.push_back(std::move(f));
  }
  WriteMjpgVideo(path, v, fps);
}

std::vector<double> Numbers(const std::string& text) {
  std::istringstream in(text);
  std::vector<double> out;
  for (double x; in >> x;) out.push_back(x);
  return out;
}

// Video time of the last gaze sample (highest gidx with a gp) by the latest vts packet at or
// before it (the first one for earlier samples), and the sample count.
constexpr const char* kTobiiPython = R"(
import gzip, json, sys
gaze, vts = {}, []
for line in gzip.open(sys.argv[1], 'rt'):
    j = json.loads(line)
    if 'gp' in j: gaze[j['gidx']] = j['ts']
    if 'vts' in j: vts.append((j['ts'], j['vts']))
vts.sort()
ts = gaze[max(gaze)]
before = [v for v in vts if v[0] <= ts]
t0, v0 = before[-1] if before else vts[0]
print(repr((ts - t0) / 1e6 + v0 / 1e6), len(gaze))
)";

TEST(RecordingDescriptor, TobiiFixtureThroughTheDescriptor) {
  HANDPOSE_REQUIRE_FIXTURES();
  HANDPOSE_REQUIRE_PYTHON_MODULE("json");
  const fs::path live = testing::FixturesDir() / "gaze" / "tobii-glasses2" / "glassesviewer-demo" / "livedata.json.gz";
  const auto py = testing::RunProcess({testing::DebianPython(), "-c", kTobiiPython, live.string()});
  ASSERT_EQ(py.exit_code, 0) << py.err;
  const auto ref = Numbers(py.out);
  ASSERT_EQ(ref.size(), 2u);

  testing::TempDir tmp;
  const std::string toml = fmt::format(
      "trial = \"rec\"\ncamera_hfov_deg = 82\nannotations = \"annotations.csv\"\n"
      "video = {{ file = \"world.avi\", start_s = 0.0 }}\ngaze = {{ file = \"{}\", format = \"tobii\" }}\n",
      live.string());
  testing::WriteText(tmp / "recording.toml", toml);
  testing::WriteText(tmp / "annotations.csv", "trial,grasp,begin_s,touch_s,end_s\nrec,body_normal,5.0,6.0,7.0\n");

  // Video time of the last sample is ref[0] (about 28 s): a 20 s video is too short.
  WriteVideo(tmp / "world.avi", 32, 18, 20 * 25, 25);
  try {
    LoadGraspRecording(ReadGraspRecordingDescriptor(tmp / "recording.toml"));
    FAIL() << "a video shorter than the gaze log was accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("world.avi"), std::string::npos) << e.what();
  }

  const int frames = static_cast<int>(std::ceil(ref[0] * 25)) + 1;
  WriteVideo(tmp / "world.avi", 32, 18, frames, 25);
  const GraspRecording r = LoadGraspRecording(ReadGraspRecordingDescriptor(tmp / "recording.toml"));
  EXPECT_EQ(r.gaze.format, io::GazeFormat::kTobiiLivedata);
  EXPECT_EQ(r.gaze.samples.size(), static_cast<std::size_t>(ref[1]));
  ASSERT_FALSE(r.gaze.video_sync.empty());
  EXPECT_NEAR(io::VideoTimeFromDeviceTime(r.gaze, r.gaze.samples.back().time_s), ref[0], 1e-6);
  EXPECT_EQ(r.annotations.items.size(), 1u);
  EXPECT_EQ(r.video.num_frames, frames);
}

// The first valid SMP row: time (s) and the binocular point of regard (px).
constexpr const char* kSmiPython = R"(
import sys
rows = [l.rstrip('\n').split('\t') for l in open(sys.argv[1], encoding='latin-1') if not l.startswith('##')]
head, data = rows[0], [r for r in rows[1:] if len(r) > 1 and r[1] == 'SMP']
c = {n: i for i, n in enumerate(head)}
def por(r, e): return float(r[c[e + ' POR X [px]']]), float(r[c[e + ' POR Y [px]']])
for r in data:
    (lx, ly), (rx, ry) = por(r, 'L'), por(r, 'R')
    if float(r[c['Pupil Confidence']]) != 0 and (lx, ly, rx, ry) != (0, 0, 0, 0):
        print(repr(int(data[0][0]) / 1e6), repr(int(r[0]) / 1e6), repr((lx + rx) / 2), repr((ly + ry) / 2), len(data))
        break
)";

TEST(RecordingDescriptor, SmiFixtureIsNormalisedByTheVideoFrame) {
  HANDPOSE_REQUIRE_FIXTURES();
  HANDPOSE_REQUIRE_PYTHON_MODULE("json");
  const fs::path smi = testing::FixturesDir() / "gaze" / "smi" / "didec_example.txt";
  const auto py = testing::RunProcess({testing::DebianPython(), "-c", kSmiPython, smi.string()});
  ASSERT_EQ(py.exit_code, 0) << py.err;
  const auto ref = Numbers(py.out);  // first SMP time, first valid time, x px, y px, SMP count
  ASSERT_EQ(ref.size(), 5u);

  testing::TempDir tmp;
  constexpr int kW = 1680, kH = 1050;  // the export has no calibration area: the video gives the size
  WriteVideo(tmp / "scene.avi", kW, kH, 6, 24);
  testing::WriteText(tmp / "annotations.csv", "trial,grasp,begin_frame,touch_frame,end_frame\nrec,neck_normal,1,2,4\n");
  testing::WriteText(tmp / "recording.toml",
                     fmt::format("trial = \"rec\"\nannotations = \"annotations.csv\"\n"
                                 "video = {{ file = \"scene.avi\", start_s = {:.6f} }}\ngaze = {{ file = \"{}\", format = \"smi\" }}\n",
                                 ref[0] - 0.01, smi.string()));
  const GraspRecording r = LoadGraspRecording(ReadGraspRecordingDescriptor(tmp / "recording.toml"));
  EXPECT_EQ(r.gaze.format, io::GazeFormat::kSmiText);
  EXPECT_EQ(r.gaze.samples.size(), static_cast<std::size_t>(ref[4]));
  const io::GazeSample* first = nullptr;
  for (const auto& s : r.gaze.samples)
    if (s.valid) {
      first = &s;
      break;
    }
  ASSERT_NE(first, nullptr);
  EXPECT_NEAR(first->time_s, ref[1], 1e-9);
  EXPECT_NEAR(first->position_norm.x(), ref[2] / kW, 1e-9);
  EXPECT_NEAR(first->position_norm.y(), ref[3] / kH, 1e-9);
}

TEST(RecordingDescriptor, GenericCsvThroughItsGazeDescriptor) {
  testing::TempDir tmp;
  constexpr int kW = 320, kH = 240;
  WriteVideo(tmp / "world.avi", kW, kH, 48, 24);  // 2 s
  // 60 Hz, ms, pixels with the origin at the bottom left, semicolons.
  std::string csv = "t_ms;gx;gy;q\n";
  for (int i = 0; i < 110; ++i)
    csv += fmt::format("{:.3f};{:.2f};{:.2f};{:.2f}\n", i * 1000.0 / 60, 10.0 + i, 200.0 - i, i % 10 == 0 ? 0.3 : 0.95);
  testing::WriteText(tmp / "eyetracker.csv", csv);
  const std::string mapping =
      "[gaze]\nfile = \"eyetracker.csv\"\nformat = \"csv\"\ndelimiter = \";\"\ntime_column = \"t_ms\"\ntime_unit = \"ms\"\n"
      "x_column = \"gx\"\ny_column = \"gy\"\nposition_unit = \"px\"\ny_up = true\nconfidence_column = \"q\"\n"
      "frame_width_px = 320\nframe_height_px = 240\n";
  testing::WriteText(tmp / "gaze.toml", mapping);
  testing::WriteText(tmp / "annotations.csv", "trial,grasp,begin_s,touch_s,end_s\nrec,top_wrapping,0.5,1.0,1.5\n");
  testing::WriteText(tmp / "recording.toml",
                     "trial = \"rec\"\nannotations = \"annotations.csv\"\n"
                     "video = { file = \"world.avi\", fps = 24, start_s = 0.0 }\ngaze = \"gaze.toml\"\n");
  const GraspRecording r = LoadGraspRecording(ReadGraspRecordingDescriptor(tmp / "recording.toml"));
  EXPECT_EQ(r.gaze.format, io::GazeFormat::kGenericCsv);
  ASSERT_EQ(r.gaze.samples.size(), 110u);
  for (int i : {0, 7, 109}) {
    const auto& s = r.gaze.samples[static_cast<std::size_t>(i)];
    EXPECT_NEAR(s.time_s, i / 60.0, 0.6e-6) << i;  // ms written with 3 decimals
    EXPECT_NEAR(s.position_norm.x(), (10.0 + i) / kW, 1e-9) << i;
    EXPECT_NEAR(s.position_norm.y(), 1.0 - (200.0 - i) / kH, 1e-9) << i;
    EXPECT_DOUBLE_EQ(s.confidence, i % 10 == 0 ? 0.3 : 0.95) << i;
  }

  // A mapping key the CSV reader does not know is a ConfigError naming the gaze descriptor.
  testing::WriteText(tmp / "gaze.toml", mapping + "x_colum = \"gx\"\n");
  try {
    LoadGraspRecording(ReadGraspRecordingDescriptor(tmp / "recording.toml"));
    FAIL() << "an unknown mapping key was accepted";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("gaze.toml"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("x_colum"), std::string::npos) << e.what();
  }

  // Pixels of a 640x480 tracker frame against a 320x240 video: refused, not silently rescaled.
  std::string other = mapping;
  other.replace(other.find("frame_width_px = 320\nframe_height_px = 240"), 41, "frame_width_px = 640\nframe_height_px = 480");
  testing::WriteText(tmp / "gaze.toml", other);
  try {
    LoadGraspRecording(ReadGraspRecordingDescriptor(tmp / "recording.toml"));
    FAIL() << "a mapping frame size that differs from the video's was accepted";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("640x480"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("320x240"), std::string::npos) << e.what();
  }
}

}  // namespace HANDPOSE_TEST_FILE_ID
}  // namespace
}  // namespace handpose::gaze
