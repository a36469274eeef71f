// Vicon Nexus CSV reader/writer on the two real exports (modern Model Outputs
// layout, legacy TRAJECTORIES layout), cross-checked against the raw text split
// here by hand, plus malformed inputs, gaps and writer round trips.
#include "handpose/mocap/vicon_csv.hpp"

#include <cmath>
#include <fstream>
#include <limits>
#include <sstream>

#include <gtest/gtest.h>

#include "handpose/core/error.hpp"
#include "handpose/mocap/c3d.hpp"
#include "handpose/mocap/mocap.hpp"
#include "testing/testing.hpp"

namespace handpose::io {
namespace {
namespace HANDPOSE_TEST_FILE_ID {

namespace fs = std::filesystem;
using handpose::testing::TempDir;
using handpose::testing::WriteText;

fs::path Csv(const std::string& name) { return handpose::testing::FixturesDir() / "vicon-csv" / name; }

std::vector<std::string> Lines(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::vector<std::string> out;
  std::string l;
  while (std::getline(in, l)) {
    if (!l.empty() && l.back() == '\r') l.pop_back();
    out.push_back(l);
  }
  return out;
}
std::vector<std::string> Cells(const std::string& l) {
  std::vector<std::string> c;
  std::stringstream s(l);
  std::string x;
  while (std::getline(s, x, ',')) c.push_back(x);
  if (!l.empty() && l.back() == ',') c.push_back("");
  return c;
}

using ::handpose::testing::ExpectInputError;

TEST(ViconCsv, LegacyTrajectoriesLayoutMatchesRawText) {
  HANDPOSE_REQUIRE_FIXTURES();
  const MocapRecording r = ReadViconCsv(Csv("Sample_Static.csv"));
  EXPECT_EQ(r.metadata.source_format, "vicon-csv");
  EXPECT_DOUBLE_EQ(r.rate_hz, 100.0);
  EXPECT_EQ(r.num_frames(), 275);
  EXPECT_EQ(r.first_frame, 1);
  EXPECT_EQ(r.repairs.Count("csv.units_row_missing_assumed_mm"), 1);
  const int m = *r.MarkerIndex("LFHD");
  EXPECT_NEAR(r.positions_mm[0](0, m), 174.5749, 1e-4);
  EXPECT_NEAR(r.positions_mm[0](1, m), 324.5130, 1e-4);
  EXPECT_NEAR(r.positions_mm[0](2, m), 1728.9440, 1e-4);
  // Every cell against a plain split of the text.
  const auto lines = Lines(Csv("Sample_Static.csv"));
  std::size_t names_line = 0;
  while (lines[names_line] != "TRAJECTORIES") ++names_line;
  names_line += 2;
  const auto names = Cells(lines[names_line]);
  int checked = 0;
  for (int f = 0; f < 275; ++f) {
    const auto cells = Cells(lines[names_line + 2 + static_cast<std::size_t>(f)]);
    ASSERT_EQ(std::stoi(cells[0]), f + 1);
    for (std::size_t c = 1; c + 2 < cells.size(); c += 3) {
      if (names[c].empty()) continue;
      const int mi = *r.MarkerIndex(names[c]);
      if (cells[c].empty()) {
        EXPECT_FALSE(r.visible(f, mi));
        continue;
      }
      ASSERT_TRUE(r.visible(f, mi));
      for (int k = 0; k < 3; ++k) ASSERT_EQ(r.positions_mm[f](k, mi), std::stod(cells[c + static_cast<std::size_t>(k)]));
      ++checked;
    }
  }
  EXPECT_EQ(checked, 275 * r.num_markers());
}

TEST(ViconCsv, ModernModelOutputsLayout) {
  HANDPOSE_REQUIRE_FIXTURES();
  const MocapRecording r = ReadViconCsv(Csv("Movement_trial.csv"));
  EXPECT_EQ(r.num_markers(), 0);  // this export has no Trajectories block
  EXPECT_EQ(r.num_frames(), 323);
  EXPECT_EQ(r.first_frame, 695);
  EXPECT_DOUBLE_EQ(r.rate_hz, 120.0);
  EXPECT_EQ(r.metadata.subject, "Test");
  const MocapChannel* a = r.FindOutput("LAnkleAngles");
  ASSERT_NE(a, nullptr);
  EXPECT_EQ(a->units, (std::vector<std::string>{"deg", "deg", "deg"}));
  EXPECT_DOUBLE_EQ(a->values(0, 0), 17.7944);
  EXPECT_DOUBLE_EQ(a->values(0, 1), 8.80793);
  EXPECT_DOUBLE_EQ(a->values(0, 2), -32.9974);
  const MocapChannel* hed = r.FindOutput("HED");
  ASSERT_NE(hed, nullptr);
  EXPECT_EQ(hed->components, (std::vector<std::string>{"RX", "RY", "RZ", "TX", "TY", "TZ", "SX", "SY", "SZ"}));
  EXPECT_EQ(hed->units[3], "mm");
  const MocapChannel* force = r.FindOutput("LAnkleForce");
  ASSERT_NE(force, nullptr);
  EXPECT_EQ(force->units[0], "N/kg");
  EXPECT_TRUE(std::isnan(force->values(0, 0)));  // empty cells on the first row
  // Total columns equal the axis row's data columns.
  const auto axis = Cells(Lines(Csv("Movement_trial.csv"))[3]);
  std::size_t axis_cols = 0;
  for (std::size_t c = 2; c < axis.size(); ++c) axis_cols += !axis[c].empty();
  std::size_t cols = 0;
  for (const auto& ch : r.model_outputs) cols += ch.components.size();
  EXPECT_EQ(cols, axis_cols);
}

TEST(ViconCsv, TrajectoriesDevicesAndGaps) {
  TempDir tmp;
  const std::string text =
      "Devices\r\n1000\r\n,,Force Plate\r\nFrame,Sub Frame,Fx\r\n,,N\r\n1,0,3.5\r\n1,1,3.6\r\n\r\n"
      "Trajectories\r\n120\r\n,,P1:RFIN,,,P1:RWRA,,\r\nFrame,Sub Frame,X,Y,Z,X,Y,Z\r\n,,m,m,m,m,m,m\r\n"
      "10,0,0.1,0.2,0.3,1,2,3\r\n11,0,,,,1.5,2.5,3.5\r\n12,0,0.4,,0.6,1,1,1\r\n\r\n";
  WriteText(tmp / "t.csv", text);
  const MocapRecording r = ReadViconCsv(tmp / "t.csv");
  EXPECT_EQ(r.marker_labels, (std::vector<std::string>{"RFIN", "RWRA"}));
  EXPECT_EQ(r.metadata.subject, "P1");
  EXPECT_EQ(r.metadata.source_point_units, "m");
  EXPECT_EQ(r.first_frame, 10);
  EXPECT_EQ(r.num_frames(), 3);
  EXPECT_DOUBLE_EQ(r.positions_mm[0](2, 0), 300.0);
  EXPECT_DOUBLE_EQ(r.positions_mm[1](1, 1), 2500.0);
  EXPECT_FALSE(r.visible(1, 0));
  EXPECT_FALSE(r.visible(2, 0));  // a partly empty triplet is a gap, not a half marker
  EXPECT_TRUE(std::isnan(r.positions_mm[2](0, 0)));
  EXPECT_EQ(r.repairs.Count("csv.empty_sample_missing"), 1);
  EXPECT_EQ(r.repairs.Count("csv.partial_sample_missing"), 1);
  r.CheckInvariants("t.csv");
}

TEST(ViconCsv, MalformedInputNamesLineAndColumn) {
  TempDir tmp;
  const fs::path p = tmp / "bad.csv";
  auto read = [&] { (void)ReadViconCsv(p); };
  const std::string head = "Trajectories\n100\n,,S:A,,\nFrame,Sub Frame,X,Y,Z\n,,mm,mm,mm\n";
  WriteText(p, head + "1,0,1,2,3\n2,0,1,abc,3\n");
  ExpectInputError(read, {p.string(), "line 7, column 4", "'abc'"});
  WriteText(p, head + "1,0,1,2,3\n3,0,1,2,3\n");
  ExpectInputError(read, {"line 7, column 1", "frame 2"});
  WriteText(p, "Trajectories\n100\n,,S:A,,\nFrame,Sub Frame,X,Y,Z\n,,furlongs,mm,mm\n1,0,1,2,3\n");
  ExpectInputError(read, {"line 5, column 3", "furlongs"});
  WriteText(p, "Trajectories\nfast\n");
  ExpectInputError(read, {"line 2", "rate"});
  WriteText(p, "Trajectories\n100\n,,S:A,\nFrame,Sub Frame,X,Y\n,,mm,mm\n1,0,1,2\n");
  ExpectInputError(read, {"line 3, column 3", "X, Y, Z"});
  WriteText(p, "Trajectories\n100\n,,S:A,,\nTime,X,Y,Z\n");
  ExpectInputError(read, {"line 4", "'Frame'"});
  WriteText(p, "hello\nworld\n");
  ExpectInputError(read, {"Trajectories or Model Outputs"});
  WriteText(p, "");
  ExpectInputError(read, {"Trajectories or Model Outputs"});
  WriteText(p, head);
  ExpectInputError(read, {"at least one data row"});
  EXPECT_THROW((void)ReadViconCsv(tmp / "missing.csv"), IoError);
}

TEST(ViconCsv, WriterRoundTripIsExact) {
  TempDir tmp;
  MocapRecording rec = MakeEmptyRecording(4, {"RFIN", "RTHB"}, 120.0);
  rec.first_frame = 100;
  rec.metadata.subject = "Sim";
  for (int f = 0; f < 4; ++f)
    for (int m = 0; m < 2; ++m) {
      if (f == 2 && m == 1) continue;
      rec.positions_mm[f].col(m) = Eigen::Vector3d(0.1 * f + 1.0 / 3.0, -m * 1e-7, 1234.5678901234 + f);
      rec.visible(f, m) = true;
    }
  MocapChannel ang{"RIndexAngles", {"X", "Y", "Z"}, {"deg", "deg", "deg"}, Eigen::MatrixXd::Constant(4, 3, 12.25)};
  ang.values(1, 2) = std::numeric_limits<double>::quiet_NaN();
  rec.model_outputs.push_back(ang);
  WriteViconCsv(tmp / "w.csv", rec);
  const auto lines = Lines(tmp / "w.csv");
  EXPECT_EQ(lines[0], "Trajectories");
  EXPECT_EQ(lines[2], ",,Sim:RFIN,,,Sim:RTHB,,");
  EXPECT_EQ(lines[3], "Frame,Sub Frame,X,Y,Z,X,Y,Z");
  const MocapRecording r = ReadViconCsv(tmp / "w.csv");
  ASSERT_EQ(r.marker_labels, rec.marker_labels);
  EXPECT_EQ(r.first_frame, 100);
  EXPECT_EQ(r.metadata.subject, "Sim");
  ASSERT_TRUE((r.visible == rec.visible).all());
  for (int f = 0; f < 4; ++f)
    for (int m = 0; m < 2; ++m)
      if (rec.visible(f, m)) {
        EXPECT_EQ(r.positions_mm[f].col(m), rec.positions_mm[f].col(m));  // shortest round-trip form
      }
  ASSERT_NE(r.FindOutput("RIndexAngles"), nullptr);
  EXPECT_TRUE(std::isnan(r.FindOutput("RIndexAngles")->values(1, 2)));
  EXPECT_EQ(r.FindOutput("RIndexAngles")->values(3, 0), 12.25);
}

TEST(ViconCsv, ReadMocapDispatches) {
  HANDPOSE_REQUIRE_FIXTURES();
  TempDir tmp;
  EXPECT_EQ(ReadMocap(Csv("Sample_Static.csv")).metadata.source_format, "vicon-csv");
  EXPECT_EQ(ReadMocap(handpose::testing::FixturesDir() / "c3d" / "shd01.c3d").metadata.source_format, "c3d");
  EXPECT_EQ(ReadMocap(handpose::testing::FixturesDir() / "hand-skeleton" / "hand_embodiment_recording.tsv")
                .metadata.source_format,
            "qualisys-tsv");
  fs::copy_file(handpose::testing::FixturesDir() / "c3d" / "shd01.c3d", tmp / "noext");
  EXPECT_EQ(ReadMocap(tmp / "noext").metadata.source_format, "c3d");
  WriteText(tmp / "x.bin", "nothing");
  ExpectInputError([&] { (void)ReadMocap(tmp / "x.bin"); }, {"x.bin", "unknown extension"});
}

}  // namespace HANDPOSE_TEST_FILE_ID
}  // namespace
}  // namespace handpose::io
