// The device-format writers of lib/synth read back with lib/io and, independently, with
// Debian's Python (numpy for .npy; a RIFF walk + PIL JPEG decoding for the .avi).
#include <gtest/gtest.h>

#include <cmath>

#include "handpose/io/annotations.hpp"
#include "handpose/eyetracking/gaze.hpp"
#include "handpose/mocap/leap.hpp"
#include "handpose/io/npy.hpp"
#include "handpose/synth/grasp_writers.hpp"
#include "testing/testing.hpp"

namespace handpose {
namespace {
namespace HANDPOSE_TEST_FILE_ID {

TEST(GraspWriters, NpyReadsBackWithIoAndNumpy) {
  testing::TempDir dir;
  const std::vector<double> v = {1234.5, 1234.5 + 1.0 / 24, -0.0, 1e-300, 3.141592653589793};
  synth::WriteNpyF8(dir / "t.npy", v);
  EXPECT_EQ(io::ReadPupilTimestamps(dir / "t.npy"), v);
  HANDPOSE_REQUIRE_PYTHON_MODULE("json");
  const auto r = testing::RunProcess({testing::DebianPython(), "-c",
                                      "import numpy as n,sys; a=n.load(sys.argv[1]); print(a.dtype, a.shape, repr(float(a[4])))",
                                      (dir / "t.npy").string()});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(r.out, "float64 (5,) 3.141592653589793\n");
}

TEST(GraspWriters, PupilCsvAnnotationsBoxesAndLeap) {
  testing::TempDir dir;
  std::vector<synth::PupilGazeRow> rows(3);
  for (int i = 0; i < 3; ++i) {
    rows[i].time_s = 100 + i / 60.0;
    rows[i].world_index = i / 2;
    rows[i].confidence = i == 1 ? 0.3 : 0.95;
    rows[i].position_norm = {0.25 + 0.1 * i, 0.8};
    rows[i].point_3d_mm = {10, 20, 500};
  }
  synth::WritePupilGazeCsv(dir / "gaze_positions.csv", rows);
  io::GazeReadOptions go;
  go.frame_size = io::FrameSize{320, 240};
  const auto g = io::ReadGaze(dir / "gaze_positions.csv", go);
  ASSERT_EQ(g.samples.size(), 3u);
  EXPECT_NEAR(g.samples[2].position_norm.x(), 0.45, 1e-12);
  EXPECT_NEAR(g.samples[2].position_norm.y(), 0.8, 1e-12);  // canonical y down survives Pupil's y up
  EXPECT_DOUBLE_EQ(g.samples[1].confidence, 0.3);
  EXPECT_EQ(g.samples[2].frame_index, 1);
  EXPECT_NEAR(g.samples[0].time_s, 100.0, 1e-6);

  synth::WriteGraspAnnotationsCsv(dir / "a.csv", {{"r1", "neck_normal", 3, 9, 20, {"1", "O1"}}, {"r1", "top_wrapping", 30, 41, 52, {"2", "O1"}}},
                                  {"index", "object"});
  const auto a = io::ReadGraspAnnotations(dir / "a.csv");
  ASSERT_EQ(a.items.size(), 2u);
  EXPECT_EQ(a.unit, io::AnnotationUnit::kFrames);
  EXPECT_EQ(a.items[1].grasp_id, 5);
  EXPECT_DOUBLE_EQ(*a.items[0].touch, 9);

  synth::WriteObjectBoxesCsv(dir / "b.csv", {{0, 10.25, 20, 30, 40, "O1"}, {1, 11, 21, 30, 40, "O1"}});
  const auto b = io::ReadObjectBoxes(dir / "b.csv");
  ASSERT_NE(b.Find(1, "O1"), nullptr);
  EXPECT_NEAR(b.Find(0, "O1")->x_px, 10.2, 0.06);  // one decimal written

  synth::LeapWriteFrame f;
  f.id = 7;
  f.time_s = 12.345678;
  synth::LeapWriteHand h;
  h.palm_mm = {0, 200, -30};
  h.palm_normal = {0, -1, 0};
  h.direction = {0, 0, -1};
  for (int k = 0; k < 5; ++k) {
    synth::LeapWriteFinger fi;
    fi.type = static_cast<io::FingerType>(k);
    fi.mcp_mm = {-30.0 + 15 * k, 200, -70};
    fi.pip_mm = fi.mcp_mm + Eigen::Vector3d(0, 0, -30);
    fi.dip_mm = fi.pip_mm + Eigen::Vector3d(0, 0, -20);
    fi.tip_mm = fi.dip_mm + Eigen::Vector3d(0, 0, -15);
    fi.direction = {0, 0, -1};
    h.fingers.push_back(fi);
  }
  f.hand = h;
  synth::LeapWriteFrame empty;
  empty.id = 8;
  empty.time_s = 12.38;
  synth::WriteLeapPlayback(dir / "l.json", "rec", {f, empty});
  const auto leap = io::ReadLeapRecording(dir / "l.json");
  ASSERT_EQ(leap.frames.size(), 2u);
  EXPECT_EQ(leap.frames_without_hand, 1u);
  EXPECT_NEAR(leap.frames[0].time_s, 12.345678, 1e-6);
  const auto v = io::Leap24DVector(leap.frames[0]);
  ASSERT_TRUE(v.has_value());
  // Wrist derived by the reader: palm - ((middle mcp - palm) . d) d = palm - 40 mm along -z.
  EXPECT_NEAR((*v)[2], 10.0, 1e-9);
  EXPECT_NEAR((*v)[9 + 3 * 2 + 2], -70 - 65, 1e-9);  // middle fingertip z
}

TEST(GraspWriters, MjpgVideoReadsBackWithOpenCvAndPython) {
  testing::TempDir dir;
  const int w = 64, h = 48, n = 7;
  {
    synth::MjpgWriter wr(dir / "v.avi", 24.0, w, h, 90);
    std::vector<std::uint8_t> bgr(static_cast<std::size_t>(w * h * 3));
    for (int k = 0; k < n; ++k) {
      for (int i = 0; i < w * h; ++i) {  // blue ramp across x, frame index in green
        bgr[3 * i] = static_cast<std::uint8_t>(4 * (i % w));
        bgr[3 * i + 1] = static_cast<std::uint8_t>(30 * k);
        bgr[3 * i + 2] = 128;
      }
      wr.WriteBgr(bgr.data());
    }
    wr.Close();
  }
  const auto info = synth::ProbeVideo(dir / "v.avi");
  EXPECT_EQ(info.frames, n);
  EXPECT_DOUBLE_EQ(info.fps, 24.0);
  EXPECT_EQ(info.width, w);
  int fw = 0, fh = 0;
  const auto rgb = synth::ReadVideoFrameRgb(dir / "v.avi", 5, &fw, &fh);
  ASSERT_EQ(fw, w);
  EXPECT_NEAR(rgb[3 * (10 * w + 40) + 1], 150, 4);  // green = 30 * 5
  EXPECT_NEAR(rgb[3 * (10 * w + 40) + 2], 160, 6);  // blue ramp at x = 40
  EXPECT_NEAR(rgb[3 * (10 * w + 40) + 0], 128, 4);
  HANDPOSE_REQUIRE_PYTHON_MODULE("PIL");
  // Independent: walk the RIFF chunks, count '00dc' frames, decode frame 5 with PIL.
  const char* script = R"(
import sys, struct, io
from PIL import Image
d = open(sys.argv[1], 'rb').read()
assert d[:4] == b'RIFF' and d[8:12] == b'AVI ' and struct.unpack('<I', d[4:8])[0] == len(d) - 8
frames = []
def walk(a, b):
    while a + 8 <= b:
        cc, n = d[a:a+4], struct.unpack('<I', d[a+4:a+8])[0]
        if cc == b'LIST':
            walk(a + 12, a + 8 + n)
        elif cc == b'00dc':
            frames.append(d[a+8:a+8+n])
        a += 8 + n + (n & 1)
walk(12, len(d))
im = Image.open(io.BytesIO(frames[5])).convert('RGB')
print(len(frames), im.size[0], im.size[1], *im.getpixel((40, 10)))
)";
  const auto r = testing::RunProcess({testing::DebianPython(), "-c", script, (dir / "v.avi").string()});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  std::istringstream in(r.out);
  int frames = 0, pw = 0, ph = 0, pr = 0, pg = 0, pb = 0;
  in >> frames >> pw >> ph >> pr >> pg >> pb;
  EXPECT_EQ(frames, n);
  EXPECT_EQ(pw, w);
  EXPECT_EQ(ph, h);
  EXPECT_NEAR(pr, rgb[3 * (10 * w + 40) + 0], 3);
  EXPECT_NEAR(pg, rgb[3 * (10 * w + 40) + 1], 3);
  EXPECT_NEAR(pb, rgb[3 * (10 * w + 40) + 2], 3);
}

}  // namespace HANDPOSE_TEST_FILE_ID
}  // namespace
}  // namespace handpose
