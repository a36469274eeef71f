// Qualisys TSV reader on the real DFKI glove recording (checked cell by cell
// against a numpy parse of the same file) and on malformed copies.
#include "handpose/mocap/qualisys_tsv.hpp"

#include <cmath>
#include <sstream>

#include <gtest/gtest.h>

#include "handpose/core/error.hpp"
#include "testing/testing.hpp"

namespace handpose::io {
namespace {
namespace HANDPOSE_TEST_FILE_ID {

namespace fs = std::filesystem;
using handpose::testing::TempDir;
using handpose::testing::WriteText;

fs::path Tsv() { return handpose::testing::FixturesDir() / "hand-skeleton" / "hand_embodiment_recording.tsv"; }

using ::handpose::testing::ExpectInputError;

TEST(QualisysTsv, RealGloveRecording) {
  HANDPOSE_REQUIRE_FIXTURES();
  const MocapRecording r = ReadQualisysTsv(Tsv());
  EXPECT_EQ(r.num_frames(), 6000);
  EXPECT_EQ(r.num_markers(), 21);
  EXPECT_DOUBLE_EQ(r.rate_hz, 100.0);
  EXPECT_EQ(r.first_frame, 1);
  EXPECT_EQ(r.marker_labels.front(), "hand_top");
  EXPECT_EQ(r.marker_labels.back(), "pillow_right");
  const int thumb = *r.MarkerIndex("thumb_tip");
  EXPECT_DOUBLE_EQ(r.positions_mm[0](0, thumb), 141.316);
  EXPECT_DOUBLE_EQ(r.positions_mm[0](2, thumb), 391.455);
  EXPECT_EQ(r.repairs.Count("tsv.frame_count_differs_from_header"), 0);
  r.CheckInvariants("tsv");
}

TEST(QualisysTsv, AgreesWithNumpyParse) {
  HANDPOSE_REQUIRE_FIXTURES();
  HANDPOSE_REQUIRE_PYTHON_MODULE("numpy");
  TempDir tmp;
  WriteText(tmp / "p.py",
            "import numpy as np, sys\n"
            "a = np.genfromtxt(sys.argv[1], delimiter='\\t', skip_header=12, usecols=range(2, 65))\n"
            "a = a.reshape(a.shape[0], 21, 3)\n"
            "gap = np.isnan(a).any(axis=2) | (a == 0).all(axis=2)\n"
            "print(a.shape[0], int(gap.sum()))\n"
            "np.savetxt(sys.stdout, np.nanmean(np.where(gap[:, :, None], np.nan, a), axis=0), fmt='%.17g')\n");
  auto res = handpose::testing::RunProcess({handpose::testing::DebianPython(), (tmp / "p.py").string(), Tsv().string()});
  ASSERT_EQ(res.exit_code, 0) << res.err;
  std::istringstream in(res.out);
  int frames = 0, gaps = 0;
  in >> frames >> gaps;
  const MocapRecording r = ReadQualisysTsv(Tsv());
  EXPECT_EQ(frames, r.num_frames());
  EXPECT_EQ(gaps, (!r.visible).count());
  EXPECT_GT(gaps, 0);
  for (int m = 0; m < 21; ++m) {
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    int n = 0;
    for (int f = 0; f < r.num_frames(); ++f)
      if (r.visible(f, m)) {
        sum += r.positions_mm[f].col(m);
        ++n;
      }
    for (int k = 0; k < 3; ++k) {
      double ref = 0;
      in >> ref;
      EXPECT_NEAR(sum(k) / n, ref, 1e-9 * std::max(1.0, std::abs(ref))) << r.marker_labels[m];
    }
  }
}

TEST(QualisysTsv, ZerosAndEmptiesAreGapsAndBadInputIsNamed) {
  TempDir tmp;
  const fs::path p = tmp / "q.tsv";
  const std::string head =
      "NO_OF_FRAMES\t3\nNO_OF_CAMERAS\t7\nNO_OF_MARKERS\t2\nFREQUENCY\t100\nMARKER_NAMES\ta\tb\n"
      "Frame\tTime\ta X\ta Y\ta Z\tb X\tb Y\tb Z\n";
  WriteText(p, head + "5\t0.0\t1\t2\t3\t0.000\t0.000\t0.000\n6\t0.01\t\t\t\t4\t5\t6\n7\t0.02\t1\t\t3\t4\t5\t6\n");
  const MocapRecording r = ReadQualisysTsv(p);
  EXPECT_EQ(r.first_frame, 5);
  EXPECT_TRUE(r.visible(0, 0));
  EXPECT_FALSE(r.visible(0, 1));
  EXPECT_FALSE(r.visible(1, 0));
  EXPECT_FALSE(r.visible(2, 0));
  EXPECT_TRUE(std::isnan(r.positions_mm[0](0, 1)));
  EXPECT_EQ(r.repairs.Count("tsv.zero_position_missing"), 1);
  EXPECT_EQ(r.repairs.Count("tsv.empty_sample_missing"), 1);
  EXPECT_EQ(r.repairs.Count("tsv.partial_sample_missing"), 1);
  r.CheckInvariants("q.tsv");

  auto read = [&] { (void)ReadQualisysTsv(p); };
  WriteText(p, head + "5\t0.0\t1\t2\tx3\t0\t0\t0\n");
  ExpectInputError(read, {p.string(), "line 7, column 5", "'x3'"});
  WriteText(p, head + "5\t0.0\t1\t2\n");
  ExpectInputError(read, {"line 7", "8 tab-separated columns"});
  WriteText(p, head + "5\t0\t1\t2\t3\t4\t5\t6\n7\t0\t1\t2\t3\t4\t5\t6\n");
  ExpectInputError(read, {"line 8, column 1", "frame 6"});
  WriteText(p, "NO_OF_FRAMES\t1\nFREQUENCY\tfast\nMARKER_NAMES\ta\n1\t0\t1\t2\t3\n");
  ExpectInputError(read, {"FREQUENCY"});
  WriteText(p, "NO_OF_FRAMES\t1\nNO_OF_MARKERS\t3\nFREQUENCY\t100\nMARKER_NAMES\ta\n");
  ExpectInputError(read, {"NO_OF_MARKERS"});
  WriteText(p, head);
  ExpectInputError(read, {"at least one frame"});
  WriteText(p, "1\t2\t3\n");
  ExpectInputError(read, {"Qualisys header"});
}

}  // namespace HANDPOSE_TEST_FILE_ID
}  // namespace
}  // namespace handpose::io
