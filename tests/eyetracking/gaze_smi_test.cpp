// SMI BeGaze text export (real excerpt) and the generic mapped CSV / TOML
// descriptor paths of ReadGaze.
#include <gtest/gtest.h>

#include <sstream>

#include "handpose/core/error.hpp"
#include "handpose/eyetracking/gaze.hpp"
#include "testing/testing.hpp"

namespace handpose::io {
namespace {
namespace HANDPOSE_TEST_FILE_ID {

namespace fs = std::filesystem;

fs::path SmiFile() { return testing::FixturesDir() / "gaze" / "smi" / "didec_example.txt"; }

TEST(SmiGaze, FixtureNeedsAFrameSize) {
  HANDPOSE_REQUIRE_FIXTURES();
  // The excerpt's header lines are blanked, so there is no Calibration Area.
  try {
    ReadGaze(SmiFile());
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("Calibration Area"), std::string::npos) << e.what();
  }
}

TEST(SmiGaze, FixtureMatchesSourcesAndPython) {
  HANDPOSE_REQUIRE_FIXTURES();
  GazeReadOptions o;
  o.frame_size = FrameSize{1280, 1024};
  const auto rec = ReadGaze(SmiFile(), o);
  EXPECT_EQ(rec.format, GazeFormat::kSmiText);
  // SOURCES.md says "16 SMP rows" and "38 ## header lines"; the file holds 15
  // SMP rows after 41 "##" lines (grep and the Python check below agree).
  ASSERT_EQ(rec.samples.size(), 15u);  // the MSG row is skipped
  EXPECT_EQ(rec.num_valid(), 15u);
  EXPECT_NEAR(rec.nominal_rate_hz, 250.0, 5.0);
  EXPECT_DOUBLE_EQ(rec.samples[0].time_s, 70590.726108);  // µs -> s
  EXPECT_DOUBLE_EQ(rec.samples[0].position_norm.x(), 858.16 / 1280);
  EXPECT_DOUBLE_EQ(rec.samples[0].position_norm.y(), 516.11 / 1024);
  const Eigen::Vector2d px = NormToPixels(rec.samples[0].position_norm, *rec.frame_size);
  EXPECT_NEAR(px.x(), 858.16, 1e-9);
  EXPECT_EQ(rec.samples[0].eye, GazeEye::kBinocular);
  EXPECT_TRUE(rec.repair_log.empty());

  HANDPOSE_REQUIRE_PYTHON_MODULE("csv");
  const auto r = testing::RunProcess(
      {testing::DebianPython(), "-c",
       "import csv\n"
       "rows = [l for l in open('" + SmiFile().string() + "') if not l.startswith('##')]\n"
       "rd = list(csv.DictReader(rows, delimiter='\\t'))\n"
       "s = [x for x in rd if x['Type'] == 'SMP']\n"
       "t = [int(x['Time']) for x in s]\n"
       "print(len(s), repr((t[-1] - t[0]) / 1e6),"
       " repr(sum((float(x['L POR X [px]']) + float(x['R POR X [px]'])) / 2 for x in s)))\n"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  std::istringstream in(r.out);
  double n = 0, dur = 0, sum_x = 0;
  in >> n >> dur >> sum_x;
  EXPECT_EQ(rec.samples.size(), static_cast<std::size_t>(n));
  EXPECT_NEAR(rec.duration_s(), dur, 1e-9);
  double mine = 0;
  for (const auto& s : rec.samples) mine += NormToPixels(s.position_norm, *rec.frame_size).x();
  EXPECT_NEAR(mine, sum_x, 1e-6);
}

const char* kSmiHeader =
    "## [iView]\n## Sample Rate:\t60\n## Calibration Area:\t1280\t960\n##\n"
    "Time\tType\tTrial\tL POR X [px]\tL POR Y [px]\tR POR X [px]\tR POR Y [px]\tPupil Confidence\tL Event Info\tR Event Info\n";

TEST(SmiGaze, HeaderSizeLostSamplesAndEyeChoice) {
  testing::TempDir tmp;
  testing::WriteText(tmp / "s.txt", std::string(kSmiHeader) +
                                        "1000000\tMSG\t1\t# Message: start\n"
                                        "1016667\tSMP\t1\t640\t480\t660\t500\t1\tFixation\tFixation\n"
                                        "1033333\tSMP\t1\t0\t0\t0\t0\t0\t-\t-\n"
                                        "1050000\tSMP\t1\t100\t200\t120\t220\t1\tBlink\tBlink\n"
                                        "1066667\tSMP\t1\t300\t300\t320\t320\t1\tSaccade\tSaccade\n");
  auto rec = ReadSmiText(tmp / "s.txt");
  ASSERT_TRUE(rec.frame_size.has_value());
  EXPECT_EQ(rec.frame_size->width_px, 1280);
  EXPECT_DOUBLE_EQ(rec.nominal_rate_hz, 60.0);
  ASSERT_EQ(rec.samples.size(), 4u);
  EXPECT_TRUE(rec.samples[0].valid);
  EXPECT_DOUBLE_EQ(rec.samples[0].position_norm.x(), 650.0 / 1280);  // mean of both eyes
  EXPECT_FALSE(rec.samples[1].valid);  // 0,0 and confidence 0: eye lost
  EXPECT_FALSE(rec.samples[2].valid);  // blink
  EXPECT_TRUE(rec.samples[3].valid);
  GazeReadOptions o;
  o.smi_eye = GazeEye::kRight;
  rec = ReadSmiText(tmp / "s.txt", o);
  EXPECT_DOUBLE_EQ(rec.samples[0].position_norm.x(), 660.0 / 1280);
  EXPECT_EQ(rec.samples[0].eye, GazeEye::kRight);
}

TEST(SmiGaze, MalformedExports) {
  testing::TempDir tmp;
  testing::WriteText(tmp / "short.txt", std::string(kSmiHeader) + "1016667\tSMP\t1\t640\t480\n");
  try {
    ReadSmiText(tmp / "short.txt");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("line 6"), std::string::npos) << e.what();
  }
  testing::WriteText(tmp / "nopor.txt", "## x\nTime\tType\tTrial\n1\tSMP\t1\n");
  EXPECT_THROW(ReadSmiText(tmp / "nopor.txt"), InputError);
  testing::WriteText(tmp / "back.txt", std::string(kSmiHeader) +
                                           "1016667\tSMP\t1\t640\t480\t660\t500\t1\t-\t-\n"
                                           "1000000\tSMP\t1\t640\t480\t660\t500\t1\t-\t-\n");
  try {
    ReadSmiText(tmp / "back.txt");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("line 7"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("backwards"), std::string::npos) << e.what();
  }
}

TEST(GenericGazeCsv, MappingFromTomlPixelsYUpMilliseconds) {
  testing::TempDir tmp;
  testing::WriteText(tmp / "g.csv", "t_ms;gx;gy;q\n0;640;720;0.9\n16.5;320;240;0.2\n33;;;0\n50;1300;480;1\n");
  const auto m = ParseGazeCsvMapping(
      "[gaze_csv]\ndelimiter = \";\"\ntime_column = \"t_ms\"\ntime_unit = \"ms\"\nx_column = \"gx\"\n"
      "y_column = \"gy\"\nposition_unit = \"px\"\ny_up = true\nconfidence_column = \"q\"\n"
      "frame_width_px = 1280\nframe_height_px = 960\n",
      "map.toml");
  GazeReadOptions o;
  o.csv_mapping = m;
  const auto rec = ReadGaze(tmp / "g.csv", o);
  ASSERT_EQ(rec.samples.size(), 4u);
  EXPECT_DOUBLE_EQ(rec.samples[1].time_s, 0.0165);
  EXPECT_DOUBLE_EQ(rec.samples[0].position_norm.x(), 0.5);
  EXPECT_DOUBLE_EQ(rec.samples[0].position_norm.y(), (960.0 - 720.0) / 960.0);  // y up -> y down
  EXPECT_FALSE(rec.samples[2].valid);  // empty position
  EXPECT_DOUBLE_EQ(rec.samples[1].confidence, 0.2);
  EXPECT_EQ(rec.num_valid(), 3u);
  ASSERT_EQ(rec.repair_log.size(), 1u);  // x = 1300 px is outside a 1280 px frame
  EXPECT_NE(rec.repair_log[0].find("1 valid samples outside"), std::string::npos);
}

TEST(GenericGazeCsv, DescriptorDispatchAndErrors) {
  testing::TempDir tmp;
  testing::WriteText(tmp / "data" / "g.csv", "time,x,y\n0.0,0.25,0.75\n0.1,0.5,0.5\n");
  testing::WriteText(tmp / "gaze.toml",
                     "[gaze]\nformat = \"csv\"\nfile = \"data/g.csv\"\ntime_column = \"time\"\n"
                     "x_column = \"x\"\ny_column = \"y\"\nposition_unit = \"normalized\"\n");
  const auto rec = ReadGaze(tmp / "gaze.toml");
  EXPECT_EQ(rec.format, GazeFormat::kGenericCsv);
  ASSERT_EQ(rec.samples.size(), 2u);
  EXPECT_DOUBLE_EQ(rec.samples[0].position_norm.y(), 0.75);
  EXPECT_DOUBLE_EQ(rec.samples[0].confidence, 1.0);

  EXPECT_THROW(ParseGazeCsvMapping("time_column = \"t\"\nx_column = \"x\"\ny_column = \"y\"\n"
                                   "position_unit = \"px\"\n",
                                   "m.toml"),
               ConfigError);  // px without a frame size
  EXPECT_THROW(ParseGazeCsvMapping("time_column = \"t\"\nx_column = \"x\"\ny_column = \"y\"\n"
                                   "position_unit = \"normalized\"\ncolour = 3\n",
                                   "m.toml"),
               ConfigError);  // unknown key
  EXPECT_THROW(ParseGazeCsvMapping("time_column = \"t\"\nx_column = \"x\"\ny_column = \"y\"\n"
                                   "position_unit = \"normalized\"\ntime_unit = \"hours\"\n",
                                   "m.toml"),
               ConfigError);
  GazeCsvMapping m = ParseGazeCsvMapping(
      "time_column = \"time\"\nx_column = \"x\"\ny_column = \"gaze_y\"\nposition_unit = \"normalized\"\n", "m.toml");
  try {
    ReadGazeCsv(tmp / "data" / "g.csv", m);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("the y column 'gaze_y'"), std::string::npos) << e.what();
  }
}

}  // namespace HANDPOSE_TEST_FILE_ID
}  // namespace
}  // namespace handpose::io
