// Regression tests for the defects found by fuzzing and crafted files (issue 17):
// each builds the smallest file that triggered one (wild write, signed overflow,
// out-of-range casts, unbounded allocation, quadratic renaming, megabyte error
// messages, deep JSON, directories) and checks the reader's answer now. The fuzz
// targets' committed crash inputs are replayed separately (tests/fuzz).
#include <cstdint>
#include <functional>
#include <limits>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "handpose/core/error.hpp"
#include "handpose/mocap/c3d.hpp"
#include "handpose/eyetracking/gaze.hpp"
#include "handpose/mocap/leap.hpp"
#include "handpose/mocap/mocap.hpp"
#include "handpose/mocap/qualisys_tsv.hpp"
#include "handpose/touch/touch_log.hpp"
#include "handpose/touch/tuio.hpp"
#include "handpose/mocap/vicon_csv.hpp"
#include "testing/testing.hpp"

namespace handpose::io {
namespace {
namespace HANDPOSE_TEST_FILE_ID {

using handpose::testing::ReadText;
using handpose::testing::TempDir;
using handpose::testing::WriteText;

// Runs `read` and returns the InputError/IoError message ("" when nothing was thrown).
template <class F>
std::string ErrorOf(F&& read) {
  try {
    read();
  } catch (const InputError& e) {
    return e.what();
  } catch (const IoError& e) {
    return e.what();
  } catch (const ConfigError& e) {  // a descriptor's own values
    return e.what();
  }
  return "";
}

// A message quotes at most ~100 characters of file content; the rest is the
// path, the record and the expectation.
constexpr std::size_t kMaxMessage = 500;

std::string ViconBlock(const std::string& kind, const std::string& unit, const std::vector<std::string>& rows) {
  std::string s = kind + "\n100\n,,Sub:A,,\nFrame,Sub Frame,X,Y,Z\n,," + unit + "," + unit + "," + unit + "\n";
  for (const auto& r : rows) s += r + "\n";
  return s;
}

TEST(HostileInput, ViconDisjointBlocksAreRefusedNotWrittenPastTheMatrix) {
  // Frames 1 and 2^32 + 1: the span wrapped to 1 frame as an int and the Model
  // Outputs row was written 2^32 rows past the matrix (exit 139 before the fix).
  TempDir tmp;
  WriteText(tmp / "v.csv", ViconBlock("Trajectories", "mm", {"1,0,1,2,3"}) + "\n" +
                               ViconBlock("Model Outputs", "deg", {"4294967297,0,1,2,3"}));
  const std::string e = ErrorOf([&] { ReadViconCsv(tmp / "v.csv"); });
  EXPECT_NE(e.find("overlap or touch"), std::string::npos) << e;
  EXPECT_NE(e.find("1..1"), std::string::npos) << e;
  EXPECT_NE(e.find("4294967297..4294967297"), std::string::npos) << e;
}

TEST(HostileInput, ViconFrameRangeIsCheckedBeforeAllocating) {
  // Frames 1 and 10^9 allocated a 10^9-frame recording (16 GB, "std::bad_alloc").
  TempDir tmp;
  WriteText(tmp / "v.csv", ViconBlock("Trajectories", "mm", {"1,0,1,2,3"}) + "\n" +
                               ViconBlock("Model Outputs", "deg", {"1000000000,0,1,2,3"}));
  const std::string e = ErrorOf([&] { ReadViconCsv(tmp / "v.csv"); });
  EXPECT_NE(e.find("spanning at most 2147483647 frames"), std::string::npos) << e;
  // Overlapping and adjacent blocks are still one recording.
  WriteText(tmp / "ok.csv", ViconBlock("Trajectories", "mm", {"1,0,1,2,3", "2,0,1,2,3"}) + "\n" +
                                ViconBlock("Model Outputs", "deg", {"3,0,1,2,3"}));
  const MocapRecording rec = ReadViconCsv(tmp / "ok.csv");
  EXPECT_EQ(rec.num_frames(), 3);
  EXPECT_EQ(rec.first_frame, 1);
}

TEST(HostileInput, ViconAndQualisysFrameAfterInt64MaxIsNotAnOverflow) {
  TempDir tmp;
  WriteText(tmp / "v.csv", ViconBlock("Trajectories", "mm", {"9223372036854775807,0,1,2,3", "1,0,1,2,3"}));
  std::string e = ErrorOf([&] { ReadViconCsv(tmp / "v.csv"); });
  EXPECT_NE(e.find("no frame after frame 9223372036854775807"), std::string::npos) << e;
  EXPECT_EQ(e.find("-9223372036854775808"), std::string::npos) << e;
  WriteText(tmp / "q.tsv",
            "NO_OF_FRAMES\t2\nNO_OF_MARKERS\t1\nFREQUENCY\t100\nDATA_INCLUDED\t3D\nMARKER_NAMES\tA\n"
            "Frame\tTime\tA X\tA Y\tA Z\n9223372036854775807\t0\t1\t2\t3\n1\t0.01\t1\t2\t3\n");
  e = ErrorOf([&] { ReadQualisysTsv(tmp / "q.tsv"); });
  EXPECT_NE(e.find("no frame after frame 9223372036854775807"), std::string::npos) << e;
  EXPECT_EQ(e.find("-9223372036854775808"), std::string::npos) << e;
}

TEST(HostileInput, ViconMetresThatOverflowMillimetresAreMissingNotVisible) {
  // 1e307 m is finite; 1e310 mm is not: it must not become a visible sample.
  TempDir tmp;
  WriteText(tmp / "v.csv", ViconBlock("Trajectories", "m", {"1,0,1e307,0,0", "2,0,0.1,0.2,0.3"}));
  const MocapRecording rec = ReadViconCsv(tmp / "v.csv");
  ASSERT_EQ(rec.num_frames(), 2);
  EXPECT_FALSE(rec.visible(0, 0));
  EXPECT_TRUE(rec.visible(1, 0));
  EXPECT_DOUBLE_EQ(rec.positions_mm[1](2, 0), 300.0);
  EXPECT_EQ(rec.repairs.Count("csv.overflow_sample_missing"), 1);
  EXPECT_NO_THROW(rec.CheckInvariants("read back"));
}

TEST(HostileInput, TuioFseqWrapsFromInt32MaxToInt32Min) {
  // last_fseq - fseq overflowed (UBSan) and, wrapped, made every frame after the
  // wrap a "late frame" that was dropped.
  TempDir tmp;
  TouchLog log;
  log.device = DeviceGeometry::IPad2();
  for (int k = 0; k < 3; ++k) log.frames.push_back(TouchFrame{0.1 * k, {TouchContact{5, 1.0 + 0.1 * k, 2.0}}});
  TuioWriteOptions w;
  w.first_fseq = std::numeric_limits<std::int32_t>::max();
  WriteTuioLog(tmp / "t.osc", log, w);
  TuioStats stats;
  const TouchLog back = ReadTuioLog(tmp / "t.osc", log.device, {}, &stats);
  EXPECT_EQ(stats.frames, 3);
  EXPECT_EQ(back.frames.size(), 3u);
  EXPECT_EQ(stats.first_fseq, std::numeric_limits<std::int32_t>::max());
  EXPECT_EQ(stats.last_fseq, std::numeric_limits<std::int32_t>::min() + 1);
  EXPECT_EQ(back.repairs.Count("tuio.late_frame_dropped"), 0);
}

TEST(HostileInput, TouchContactsAtOnceAreLimited) {
  TempDir tmp;
  // CSV: the 101st simultaneous contact.
  std::string csv = "# units = in\ntime_s,contact_id,x,y,phase\n";
  for (int id = 0; id <= 100; ++id) csv += "0.5," + std::to_string(id) + ",1,1,begin\n";
  WriteText(tmp / "t.csv", csv);
  std::string e = ErrorOf([&] { ReadTouchCsv(tmp / "t.csv", DeviceGeometry::IPad2()); });
  EXPECT_NE(e.find("line 103"), std::string::npos) << e;
  EXPECT_NE(e.find("at most 100 contacts active at once"), std::string::npos) << e;
  // 100 at once are fine, also when every one moves in every later row.
  csv = "# units = in\ntime_s,contact_id,x,y,phase\n";
  for (int id = 0; id < 100; ++id) csv += "0," + std::to_string(id) + ",1,1,begin\n";
  for (int k = 1; k <= 50; ++k)
    for (int id = 0; id < 100; ++id) csv += std::to_string(k) + "," + std::to_string(id) + ",1,1.5,move\n";
  WriteText(tmp / "ok.csv", csv);
  const TouchLog ok = ReadTouchCsv(tmp / "ok.csv", DeviceGeometry::IPad2());
  std::size_t stored = 0;
  for (const auto& f : ok.frames) stored += f.contacts.size();
  EXPECT_EQ(ok.frames.size(), 51u);  // event times 0..50; the closing ends share t = 50
  EXPECT_LE(stored, 100u * ok.frames.size());

  // TUIO: an alive message with 101 session ids.
  TouchLog log;
  log.device = DeviceGeometry::IPad2();
  TouchFrame f{0.0, {}};
  for (int id = 0; id <= 100; ++id) f.contacts.push_back(TouchContact{id, 1.0, 1.0});
  log.frames.push_back(f);
  WriteTuioLog(tmp / "t.osc", log);
  e = ErrorOf([&] { ReadTuioLog(tmp / "t.osc", log.device); });
  EXPECT_NE(e.find("at most 100 contacts alive at once"), std::string::npos) << e;
  EXPECT_NE(e.find("101 session ids"), std::string::npos) << e;
}

TEST(HostileInput, ErrorsQuoteAtMostAHundredCharactersOfTheFile) {
  TempDir tmp;
  // A touch CSV row with 10^6 fields gave a 4,000,131-byte message.
  std::string row;
  for (int i = 0; i < 1000000; ++i) row += "0,";
  WriteText(tmp / "t.csv", "# units = in\ntime_s,contact_id,x,y,phase\n" + row + "\n");
  std::string e = ErrorOf([&] { ReadTouchCsv(tmp / "t.csv", DeviceGeometry::IPad2()); });
  EXPECT_NE(e.find("1000001 fields"), std::string::npos) << e.substr(0, 300);
  EXPECT_LT(e.size(), kMaxMessage) << e.substr(0, 300);
  // A long cell in the other text readers.
  const std::string big(100000, '7');
  WriteText(tmp / "v.csv", ViconBlock("Trajectories", "mm", {"1,0,1,2,x" + big}));
  e = ErrorOf([&] { ReadViconCsv(tmp / "v.csv"); });
  EXPECT_NE(e.find("... (100001 bytes)"), std::string::npos) << e.substr(0, 300);
  EXPECT_LT(e.size(), kMaxMessage);
  WriteText(tmp / "q.tsv", "NO_OF_FRAMES\t1\nFREQUENCY\tx" + big + "\nMARKER_NAMES\tA\n");
  e = ErrorOf([&] { ReadQualisysTsv(tmp / "q.tsv"); });
  EXPECT_LT(e.size(), kMaxMessage) << e.substr(0, 300);
  EXPECT_NE(e.find("FREQUENCY"), std::string::npos) << e.substr(0, 300);
  // Control bytes are escaped, not written to the terminal.
  WriteText(tmp / "c.csv", "# units = in\ntime_s,contact_id,x,y,phase\n0,1,1,1,be\x1b[2Jgin\n");
  e = ErrorOf([&] { ReadTouchCsv(tmp / "c.csv", DeviceGeometry::IPad2()); });
  EXPECT_EQ(e.find('\x1b'), std::string::npos) << e;
  EXPECT_NE(e.find("\\x1B"), std::string::npos) << e;
}

TEST(HostileInput, AnUnrelatedFileNamedAsGazeDataIsNotEchoed) {
  // /etc/passwd named as an SMI export printed its first line.
  TempDir tmp;
  WriteText(tmp / "passwd", "root:x:0:0:root:/root:/bin/bash\ndaemon:x:1:1:daemon:/usr/sbin:/usr/sbin/nologin\n");
  const std::string e = ErrorOf([&] { ReadSmiText(tmp / "passwd"); });
  EXPECT_NE(e.find("column"), std::string::npos) << e;
  EXPECT_EQ(e.find("root:x"), std::string::npos) << e;
  EXPECT_NE(e.find("one field of 31 bytes, no delimiter"), std::string::npos) << e;
}

// Found by the gaze_descriptor fuzz target (tests/fuzz/regressions/gaze_descriptor): the
// descriptor's own values (format, units, delimiter, column names) were echoed in full.
TEST(HostileInput, GazeDescriptorValuesAreQuotedWithTheBound) {
  TempDir tmp;
  const std::string huge(3000, 'F');
  const std::vector<std::string> descriptors = {
      "[gaze]\nformat = \"" + huge + "\"\nfile = \"x.csv\"\n",
      "[gaze]\nformat = \"tobii\"\nfile = \"x.json\"\n" + huge + " = 1\n",
      "[gaze]\nformat = \"csv\"\nfile = \"x.csv\"\ntime_column = \"t\"\nx_column = \"x\"\ny_column = \"y\"\n"
      "position_unit = \"normalized\"\ntime_unit = \"" + huge + "\"\n",
      "[gaze]\nformat = \"csv\"\nfile = \"x.csv\"\ntime_column = \"" + huge + "\"\nx_column = \"x\"\ny_column = \"y\"\n"
      "position_unit = \"normalized\"\ntime_unit = \"s\"\n"};
  WriteText(tmp / "x.csv", "t,x,y\n0,1,1\n");
  for (const std::string& d : descriptors) {
    WriteText(tmp / "recording.toml", d);
    const std::string e = ErrorOf([&] { ReadGaze(tmp / "recording.toml"); });
    EXPECT_LT(e.size(), 600u) << e;
    EXPECT_NE(e.find("(3000 bytes)"), std::string::npos) << e;
  }
}

TEST(HostileInput, SmiCalibrationAreaBeyondIntIsAnError) {
  // static_cast<int>(1e10): undefined behaviour (UBSan), garbage frame size in release.
  TempDir tmp;
  WriteText(tmp / "s.txt",
            "## Calibration Area:\t1e10\t960\nTime\tType\tTrial\tL POR X [px]\tL POR Y [px]\n1000\tSMP\t1\t1\t1\n");
  const std::string e = ErrorOf([&] { ReadSmiText(tmp / "s.txt"); });
  EXPECT_NE(e.find("line 1"), std::string::npos) << e;
  EXPECT_NE(e.find("Calibration Area"), std::string::npos) << e;
  EXPECT_NE(e.find("1..2147483647"), std::string::npos) << e;
}

TEST(HostileInput, LeapIdBeyondInt64IsAnError) {
  TempDir tmp;
  WriteText(tmp / "l.json", R"({"frames": [{"timestamp": 1, "id": 1e300, "hands": []}]})");
  const std::string e = ErrorOf([&] { ReadLeapRecording(tmp / "l.json"); });
  EXPECT_NE(e.find("frame 0"), std::string::npos) << e;
  EXPECT_NE(e.find("an integer 'id' (64-bit)"), std::string::npos) << e;
  WriteText(tmp / "ok.json", R"({"frames": [{"timestamp": 1, "id": 9.0e15, "hands": []}]})");
  EXPECT_EQ(ReadLeapRecording(tmp / "ok.json").frames.at(0).id, 9000000000000000);
}

TEST(HostileInput, GazeMappingPixelCountsAreRangeCheckedBeforeTheIntCast) {
  // A gaze CSV mapping's frame_width_px = 3e9 (int64 in TOML) wrapped to a negative int.
  auto config_error = [](const std::function<void()>& parse) {
    try {
      parse();
    } catch (const ConfigError& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  const std::string e = config_error([] {
    ParseGazeCsvMapping("time_column = \"t\"\nx_column = \"x\"\ny_column = \"y\"\nposition_unit = \"px\"\n"
                        "frame_width_px = 3000000000\nframe_height_px = 720\n",
                        "map.toml");
  });
  EXPECT_NE(e.find("below 2^31"), std::string::npos) << e;
}

TEST(HostileInput, DeeplyNestedJsonIsRefusedWithABoundedMessage) {
  // 67K levels overflowed the stack while the error message printed the value.
  TempDir tmp;
  const std::string deep = std::string(100000, '[') + std::string(100000, ']');
  WriteText(tmp / "livedata.json", "{\"ts\": 1, \"s\": 0, \"gp\": " + deep + "}\n");
  std::string e = ErrorOf([&] { ReadTobiiLivedata(tmp / "livedata.json"); });
  EXPECT_NE(e.find("line 1"), std::string::npos) << e.substr(0, 300);
  EXPECT_NE(e.find("nested at most 64 levels deep"), std::string::npos) << e.substr(0, 300);
  EXPECT_LT(e.size(), kMaxMessage);
  WriteText(tmp / "leap.json", "{\"frames\": [{\"timestamp\": 1, \"hands\": " + deep + "}]}");
  e = ErrorOf([&] { ReadLeapRecording(tmp / "leap.json"); });
  EXPECT_NE(e.find("nested at most 64 levels deep"), std::string::npos) << e.substr(0, 300);
  EXPECT_LT(e.size(), kMaxMessage);
  // A wrong but shallow value is quoted, cut to the limit.
  std::string wide = "[1";
  for (int i = 0; i < 5000; ++i) wide += ", 1";
  WriteText(tmp / "wide.json", "{\"ts\": 1, \"s\": 0, \"gp\": " + wide + "]}\n");
  e = ErrorOf([&] { ReadTobiiLivedata(tmp / "wide.json"); });
  EXPECT_NE(e.find("'gp' as an array of 2 numbers"), std::string::npos) << e.substr(0, 300);
  EXPECT_LT(e.size(), kMaxMessage);
  // A number beyond double is a bounded error too (the library's out_of_range).
  WriteText(tmp / "huge.json", "{\"ts\": 1, \"s\": 0, \"gp\": [" + std::string(5000, '1') + ", 2]}\n");
  e = ErrorOf([&] { ReadTobiiLivedata(tmp / "huge.json"); });
  EXPECT_NE(e.find("number overflow"), std::string::npos) << e.substr(0, 300);
  EXPECT_LT(e.size(), kMaxMessage);
}

TEST(HostileInput, ADirectoryIsNotAnEmptyFile) {
  TempDir tmp;
  for (const auto& read : std::vector<std::function<void()>>{
           [&] { ReadC3d(tmp.path()); }, [&] { ReadTuioLog(tmp.path(), DeviceGeometry::IPad2()); },
           [&] { ReadViconCsv(tmp.path()); }, [&] { ReadTouchCsv(tmp.path(), DeviceGeometry::IPad2()); },
           [&] { ReadTobiiLivedata(tmp.path()); }, [&] { ReadLeapRecording(tmp.path()); }}) {
    const std::string e = ErrorOf(read);
    EXPECT_NE(e.find(tmp.path().string() + ": is a directory"), std::string::npos) << e;
    EXPECT_EQ(e.find("byte 0"), std::string::npos) << e;
  }
}

TEST(HostileInput, C3dDuplicateLabelsAreRenamedUniquely) {
  // 20,400 equal labels (a 347 KB file) took 37 s: each rename probed every
  // earlier suffix. The reader's renaming is checked here; its cost is counted in
  // tests/core/unique_names_test.cpp (MakeNamesUnique, which the reader uses).
  TempDir tmp;
  const int n = 20400;
  MocapRecording rec = MakeEmptyRecording(1, std::vector<std::string>(n, "A"), 100.0);
  rec.positions_mm[0].col(0) = Eigen::Vector3d(1, 2, 3);
  rec.visible(0, 0) = true;
  WriteC3d(tmp / "dup.c3d", rec);
  const MocapRecording back = ReadC3d(tmp / "dup.c3d");
  ASSERT_EQ(back.num_markers(), n);
  EXPECT_EQ(back.marker_labels[0], "A");
  EXPECT_EQ(back.marker_labels[1], "A_2");
  EXPECT_EQ(back.marker_labels[n - 1], "A_" + std::to_string(n));
  EXPECT_EQ(back.repairs.Count("c3d.label_duplicate_renamed"), n - 1);
  // A label that already looks like a renamed one keeps the names unique.
  MocapRecording mixed = MakeEmptyRecording(1, {"B", "B_2", "B", "B_2"}, 100.0);
  WriteC3d(tmp / "mixed.c3d", mixed);
  const auto labels = ReadC3d(tmp / "mixed.c3d").marker_labels;
  EXPECT_EQ(labels, (std::vector<std::string>{"B", "B_2", "B_3", "B_2_2"}));
}

TEST(HostileInput, C3dHeaderCountsEveryFrameWhenTheFirstFrameIsZero) {
  // first_frame 0 wrote header words 4-5 as 1 and N-1: one frame fewer than stored.
  TempDir tmp;
  const int n = 5;
  MocapRecording rec = MakeEmptyRecording(n, {"M"}, 100.0);
  rec.first_frame = 0;
  for (int f = 0; f < n; ++f) {
    rec.positions_mm[static_cast<std::size_t>(f)].col(0) = Eigen::Vector3d(f, 2, 3);
    rec.visible(f, 0) = true;
  }
  WriteC3d(tmp / "zero.c3d", rec);
  const std::string bytes = ReadText(tmp / "zero.c3d");
  auto word = [&](int w) {  // 1-based 16-bit header word, Intel byte order
    return static_cast<int>(static_cast<unsigned char>(bytes[2 * (w - 1)])) |
           (static_cast<int>(static_cast<unsigned char>(bytes[2 * (w - 1) + 1])) << 8);
  };
  EXPECT_EQ(word(4), 1);
  EXPECT_EQ(word(5), n);  // words 4-5 describe n frames, as POINT:FRAMES does
  const MocapRecording back = ReadC3d(tmp / "zero.c3d");
  EXPECT_EQ(back.num_frames(), n);
  EXPECT_EQ(back.first_frame, 0);
  EXPECT_EQ(back.repairs.Count("c3d.frames_from_trial_fields"), 0);
  EXPECT_DOUBLE_EQ(back.positions_mm[n - 1](0, 0), n - 1);
}

}  // namespace HANDPOSE_TEST_FILE_ID
}  // namespace
}  // namespace handpose::io
