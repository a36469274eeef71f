// Pupil Labs exports: real fixtures checked against SOURCES.md and against
// Python's csv module; malformed variants built in a TempDir.
#include <gtest/gtest.h>

#include <cmath>
#include <sstream>

#include "handpose/core/error.hpp"
#include "handpose/eyetracking/gaze.hpp"
#include "handpose/gaze/gaze_preprocess.hpp"
#include "testing/python_numbers.hpp"
#include "testing/testing.hpp"

namespace handpose::io {
namespace {
namespace HANDPOSE_TEST_FILE_ID {

namespace fs = std::filesystem;

fs::path PupilDir() { return testing::FixturesDir() / "gaze" / "pupil-core"; }

std::vector<double> Python(const std::string& script) { return testing::PythonNumbers(script); }

std::size_t CountEye(const GazeRecording& r, GazeEye eye) {
  std::size_t n = 0;
  for (const auto& s : r.samples) n += s.eye == eye;
  return n;
}

TEST(PupilGaze, TutorialExportMatchesSources) {
  HANDPOSE_REQUIRE_FIXTURES();
  const auto rec = ReadGaze(PupilDir() / "pupil-tutorials" / "gaze_positions.csv");
  EXPECT_EQ(rec.format, GazeFormat::kPupilCsv);
  ASSERT_EQ(rec.samples.size(), 2054u);
  EXPECT_NEAR(rec.duration_s(), 6.9, 0.05);
  EXPECT_EQ(rec.samples.size() - CountEye(rec, GazeEye::kBinocular), 465u);  // monocular rows
  EXPECT_GT(rec.nominal_rate_hz, 200);  // ~300 Hz
  EXPECT_EQ(rec.clock.name, "pupil");
  const auto& s0 = rec.samples.front();
  EXPECT_DOUBLE_EQ(s0.time_s, 329367.897894);
  EXPECT_EQ(s0.frame_index, 417);
  EXPECT_DOUBLE_EQ(s0.confidence, 0.9800581474643524);
  // norm_pos (bottom-left origin, y up) -> canonical top-left, y down.
  EXPECT_DOUBLE_EQ(s0.position_norm.x(), 0.501013401785833);
  EXPECT_DOUBLE_EQ(s0.position_norm.y(), 1.0 - 0.48943624382641693);
  EXPECT_EQ(s0.eye, GazeEye::kBinocular);
  ASSERT_TRUE(s0.point_3d_mm.has_value());
  EXPECT_DOUBLE_EQ(s0.point_3d_mm->z(), 133.25728783909278);
  ASSERT_TRUE(s0.direction.has_value());
  EXPECT_NEAR(s0.direction->norm(), 1.0, 1e-12);
  EXPECT_EQ(rec.samples.back().frame_index, 624);
}

TEST(PupilGaze, LegacyHeaderMatchesSources) {
  HANDPOSE_REQUIRE_FIXTURES();
  const auto rec = ReadGaze(PupilDir() / "gaze2svg-legacy" / "gaze_positions.csv");
  ASSERT_EQ(rec.samples.size(), 1324u);
  EXPECT_NEAR(rec.duration_s(), 5.5, 0.05);
  EXPECT_EQ(rec.samples.size() - CountEye(rec, GazeEye::kBinocular), 1133u);
  EXPECT_EQ(rec.samples[0].eye, GazeEye::kRight);  // base_data "...-0": eye0 is the right-eye camera
  EXPECT_EQ(rec.samples[1].eye, GazeEye::kLeft);
  EXPECT_EQ(rec.samples[0].frame_index, 0);
  EXPECT_DOUBLE_EQ(rec.samples[0].position_norm.y(), 1.0 - 0.8894343436993217);
}

TEST(PupilGaze, CountsAndSumsAgreeWithPythonCsv) {
  HANDPOSE_REQUIRE_FIXTURES();
  HANDPOSE_REQUIRE_PYTHON_MODULE("csv");
  for (const char* sub : {"pupil-tutorials", "gaze2svg-legacy"}) {
    const fs::path p = PupilDir() / sub / "gaze_positions.csv";
    const auto ref = Python(
        "import csv\n"
        "rows = list(csv.DictReader(open('" + p.string() + "')))\n"
        "tk = 'gaze_timestamp' if 'gaze_timestamp' in rows[0] else 'timestamp'\n"
        "t = [float(r[tk]) for r in rows]\n"
        "mono = sum(1 for r in rows if len(r['base_data'].split()) == 1)\n"
        "c = [float(r['confidence']) for r in rows]\n"
        "x = [float(r['norm_pos_x']) for r in rows]; y = [1 - float(r['norm_pos_y']) for r in rows]\n"
        "keep = [i for i in range(len(rows)) if c[i] >= 0.6]\n"
        "out = sum(1 for i in range(len(rows)) if c[i] > 0 and not (0 <= x[i] <= 1 and 0 <= y[i] <= 1))\n"
        "print(len(rows), repr(t[-1] - t[0]), mono, len(keep), repr(sum(y[i] for i in keep)), out)\n");
    ASSERT_EQ(ref.size(), 6u);
    const auto rec = ReadPupilGazeCsv(p);
    EXPECT_EQ(rec.samples.size(), static_cast<std::size_t>(ref[0])) << sub;
    EXPECT_DOUBLE_EQ(rec.duration_s(), ref[1]) << sub;
    EXPECT_EQ(rec.samples.size() - CountEye(rec, GazeEye::kBinocular), static_cast<std::size_t>(ref[2])) << sub;
    const auto kept = gaze::DropLowConfidence(rec, 0.6);
    ASSERT_EQ(kept.samples.size(), static_cast<std::size_t>(ref[3])) << sub;
    double sum_y = 0;
    for (const auto& s : kept.samples) sum_y += s.position_norm.y();
    EXPECT_NEAR(sum_y, ref[4], 1e-9) << sub;
    // Gaze outside the world frame is kept and counted (default policy).
    ASSERT_FALSE(rec.repair_log.empty()) << sub;
    EXPECT_NE(rec.repair_log[0].find(std::to_string(static_cast<int>(ref[5])) + " valid samples outside"),
              std::string::npos)
        << rec.repair_log[0];
  }
}

TEST(PupilGaze, OutOfFramePolicies) {
  HANDPOSE_REQUIRE_FIXTURES();
  const fs::path p = PupilDir() / "pupil-tutorials" / "gaze_positions.csv";
  const auto keep = ReadPupilGazeCsv(p);
  std::size_t outside = 0;
  for (const auto& s : keep.samples) {
    const auto& q = s.position_norm;
    outside += s.valid && !(q.x() >= 0 && q.x() <= 1 && q.y() >= 0 && q.y() <= 1);
  }
  // 34 rows lie outside, 3 of them with confidence 0 (not valid); Python cross-check in
  // CountsAndSumsAgreeWithPythonCsv.
  ASSERT_EQ(outside, 31u);
  GazeReadOptions o;
  o.out_of_frame = OutOfFramePolicy::kClamp;
  const auto clamped = ReadPupilGazeCsv(p, o);
  for (const auto& s : clamped.samples) {
    if (!s.valid) continue;  // the policy applies to valid samples only
    EXPECT_GE(s.position_norm.minCoeff(), 0.0);
    EXPECT_LE(s.position_norm.maxCoeff(), 1.0);
  }
  o.out_of_frame = OutOfFramePolicy::kInvalidate;
  EXPECT_EQ(ReadPupilGazeCsv(p, o).num_valid(), keep.num_valid() - outside);
  o.out_of_frame = OutOfFramePolicy::kError;
  try {
    ReadPupilGazeCsv(p, o);
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("gaze_positions.csv: line "), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("inside the scene frame"), std::string::npos) << e.what();
  }
}

TEST(PupilGaze, InfoPlayerJsonGivesTheClockOrigin) {
  HANDPOSE_REQUIRE_FIXTURES();
  const fs::path info = PupilDir() / "vedb-test-recording" / "info.player.json";
  const auto pi = ReadPupilInfo(info);
  EXPECT_DOUBLE_EQ(pi.start_time_synced_s, 2294.807856069);
  EXPECT_DOUBLE_EQ(pi.start_time_system_s, 1570725800.220913);
  EXPECT_NEAR(pi.duration_s, 21.111775958999715, 1e-12);
  EXPECT_EQ(pi.software_version, "1.16.95");
  // A gaze export next to it picks the origin up.
  testing::TempDir tmp;
  testing::WriteText(tmp / "info.player.json", testing::ReadText(info));
  testing::WriteText(tmp / "exports" / "000" / "gaze_positions.csv",
                     "gaze_timestamp,world_index,confidence,norm_pos_x,norm_pos_y\n"
                     "2295.0,1,0.9,0.5,0.25\n2295.01,1,0.95,0.5,0.5\n");
  const auto rec = ReadGaze(tmp / "exports" / "000");
  ASSERT_TRUE(rec.clock.unix_offset_s.has_value());
  EXPECT_DOUBLE_EQ(*rec.clock.unix_offset_s, 1570725800.220913 - 2294.807856069);
  EXPECT_DOUBLE_EQ(rec.samples[0].position_norm.y(), 0.75);
}

TEST(PupilGaze, FixationsAndBlinks) {
  HANDPOSE_REQUIRE_FIXTURES();
  const auto fix = ReadPupilFixations(PupilDir() / "pupil-tutorials" / "fixations.csv");
  ASSERT_EQ(fix.size(), 36u);
  EXPECT_EQ(fix[0].id, 65);
  EXPECT_DOUBLE_EQ(fix[0].start_s, 329367.8728605);
  EXPECT_NEAR(fix[0].duration_s, 0.2027644999907352, 1e-15);  // stored in ms
  EXPECT_EQ(fix[0].start_frame, 417);
  EXPECT_EQ(fix[0].end_frame, 423);
  const auto blinks = ReadPupilBlinks(PupilDir() / "pupil-tutorials" / "blinks.csv");
  ASSERT_EQ(blinks.size(), 3u);
  EXPECT_DOUBLE_EQ(blinks[0].start_s, 329368.551824);
  EXPECT_NEAR(blinks[0].duration_s, 0.37548899999819696, 1e-15);  // stored in s
  EXPECT_NEAR(blinks[0].end_s - blinks[0].start_s, blinks[0].duration_s, 1e-6);
}

void ExpectError(const fs::path& p, const std::string& needle1, const std::string& needle2,
                 const GazeReadOptions& o = {}) {
  testing::ExpectInputError([&] { ReadPupilGazeCsv(p, o); }, {p.string(), needle1, needle2});
}

TEST(PupilGaze, MalformedExports) {
  testing::TempDir tmp;
  const std::string header = "gaze_timestamp,world_index,confidence,norm_pos_x,norm_pos_y\n";
  testing::WriteText(tmp / "missing.csv", "gaze_timestamp,world_index,confidence,norm_pos_x\n1.0,0,0.9,0.5\n");
  ExpectError(tmp / "missing.csv", "header", "norm_pos_y");
  testing::WriteText(tmp / "zero.csv", header + "1.0,0,0,0.5,0.5\n1.1,0,0.0,0.4,0.5\n");
  ExpectError(tmp / "zero.csv", "at least one valid gaze sample", "none of 2");
  testing::WriteText(tmp / "back.csv", header + "1.0,0,0.9,0.5,0.5\n1.2,0,0.9,0.5,0.5\n1.1,0,0.9,0.5,0.5\n");
  ExpectError(tmp / "back.csv", "line 4", "do not go backwards");
  GazeReadOptions sort;
  sort.sort_unordered = true;
  const auto sorted = ReadPupilGazeCsv(tmp / "back.csv", sort);
  EXPECT_DOUBLE_EQ(sorted.samples[1].time_s, 1.1);
  ASSERT_EQ(sorted.repair_log.size(), 1u);
  EXPECT_NE(sorted.repair_log[0].find("line 4"), std::string::npos) << sorted.repair_log[0];
  testing::WriteText(tmp / "fields.csv", header + "1.0,0,0.9,0.5,0.5\n1.1,0,0.9,0.5\n");
  ExpectError(tmp / "fields.csv", "line 3", "5 fields");
  testing::WriteText(tmp / "nan.csv", header + "1.0,0,0.9,abc,0.5\n");
  ExpectError(tmp / "nan.csv", "line 2", "norm_pos_x");
  testing::WriteText(tmp / "conf.csv", header + "1.0,0,1.7,0.5,0.5\n");
  ExpectError(tmp / "conf.csv", "line 2", "confidence in [0, 1]");
  testing::WriteText(tmp / "empty.csv", "");
  ExpectError(tmp / "empty.csv", "line 1", "header");
  EXPECT_THROW(ReadGaze(tmp / "nonexistent.csv"), IoError);
  testing::WriteText(tmp / "other.csv", "a,b\n1,2\n");
  EXPECT_THROW(ReadGaze(tmp / "other.csv"), InputError);  // not Pupil and no mapping
}

}  // namespace HANDPOSE_TEST_FILE_ID
}  // namespace
}  // namespace handpose::io
