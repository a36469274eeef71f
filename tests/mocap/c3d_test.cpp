// C3D reader/writer against the real fixtures: nine encodings of one trial must
// decode identically, SOURCES.md spot values, an independent numpy decode of the
// raw point block, C3D/CSV pairs of the same Vicon Nexus trial, malformed copies
// and writer round trips.
#include "handpose/mocap/c3d.hpp"

#include <bit>
#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>
#include <sstream>

#include <gtest/gtest.h>

#include "handpose/core/error.hpp"
#include "handpose/core/rng.hpp"
#include "handpose/mocap/mocap.hpp"
#include "handpose/mocap/vicon_csv.hpp"
#include "testing/testing.hpp"

namespace handpose::io {
namespace {
namespace HANDPOSE_TEST_FILE_ID {

namespace fs = std::filesystem;
using handpose::testing::TempDir;

fs::path C3d(const std::string& name) { return handpose::testing::FixturesDir() / "c3d" / name; }

std::string Slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}
void Spit(const fs::path& p, const std::string& bytes) {
  std::ofstream out(p, std::ios::binary);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
}

// Test-side walk of an Intel parameter chain (written here, not shared with the
// reader): returns the byte offset of the record whose name is `name` in group `group`.
struct ParamLoc {
  std::size_t record = 0;        // first byte of the record
  std::size_t offset_field = 0;  // the int16 "offset to next"
  std::size_t dims = 0;          // the dimension count byte
  std::size_t data = 0;          // first data byte
};
ParamLoc FindParam(const std::string& b, const std::string& group, const std::string& name) {
  const std::size_t start = (static_cast<unsigned char>(b[0]) - 1) * 512 + 4;
  int gid = 0;
  for (int pass = 0; pass < 2; ++pass) {
    std::size_t pos = start;
    while (pos + 4 < b.size()) {
      const int n = std::abs(static_cast<signed char>(b[pos]));
      const int id = static_cast<signed char>(b[pos + 1]);
      if (n == 0 || id == 0) break;
      const std::string rname = b.substr(pos + 2, static_cast<std::size_t>(n));
      const std::size_t off_field = pos + 2 + static_cast<std::size_t>(n);
      const int off = static_cast<std::int16_t>(static_cast<unsigned char>(b[off_field]) |
                                                (static_cast<unsigned char>(b[off_field + 1]) << 8));
      if (pass == 0 && id < 0 && rname == group) gid = -id;
      if (pass == 1 && id == gid && rname == name) {
        ParamLoc loc{pos, off_field, off_field + 3, 0};
        loc.data = loc.dims + 1 + static_cast<unsigned char>(b[loc.dims]);
        return loc;
      }
      if (off == 0) break;
      pos = off_field + static_cast<std::size_t>(off);
    }
  }
  ADD_FAILURE() << "parameter " << group << ":" << name << " not found";
  return {};
}
void PutLe16(std::string& b, std::size_t off, int v) {
  b[off] = static_cast<char>(v & 0xff);
  b[off + 1] = static_cast<char>((v >> 8) & 0xff);
}
int GetLe16(const std::string& b, std::size_t off) {
  return static_cast<unsigned char>(b[off]) | (static_cast<unsigned char>(b[off + 1]) << 8);
}

using ::handpose::testing::ExpectInputError;

void ExpectSameRecording(const MocapRecording& a, const MocapRecording& b, double rel_tol, const std::string& what,
                         double* max_diff = nullptr) {
  ASSERT_EQ(a.num_frames(), b.num_frames()) << what;
  ASSERT_EQ(a.marker_labels, b.marker_labels) << what;
  ASSERT_TRUE((a.visible == b.visible).all()) << what;
  double worst = 0;
  for (int f = 0; f < a.num_frames(); ++f)
    for (int m = 0; m < a.num_markers(); ++m) {
      if (!a.visible(f, m)) {
        EXPECT_TRUE(b.positions_mm[f].col(m).array().isNaN().all());
        continue;
      }
      for (int k = 0; k < 3; ++k) {
        const double x = a.positions_mm[f](k, m), y = b.positions_mm[f](k, m);
        worst = std::max(worst, std::abs(x - y));
        ASSERT_NEAR(x, y, rel_tol * std::max(1.0, std::abs(x))) << what << " frame " << f << " marker " << m;
      }
    }
  if (max_diff) *max_diff = std::max(*max_diff, worst);
}

TEST(C3d, NineEncodingsOfOneTrialDecodeIdentically) {
  HANDPOSE_REQUIRE_FIXTURES();
  const MocapRecording ref = ReadC3d(C3d("Eb015pr.c3d"));  // Intel float
  EXPECT_EQ(ref.num_frames(), 450);
  EXPECT_EQ(ref.num_markers(), 26);
  EXPECT_EQ(ref.first_frame, 1);
  EXPECT_DOUBLE_EQ(ref.rate_hz, 50.0);
  EXPECT_EQ(ref.marker_labels.front(), "RFT1");
  EXPECT_EQ(ref.marker_labels[25], "pv4");
  EXPECT_EQ(ref.metadata.analog_channels, 16);
  EXPECT_DOUBLE_EQ(ref.metadata.analog_rate_hz, 200.0);
  EXPECT_GT((!ref.visible).count(), 0);  // the trial has gaps
  double max_diff = 0;
  for (const char* name : {"Eb015pi.c3d", "Eb015si.c3d", "Eb015sr.c3d", "Eb015vi.c3d", "Eb015vr.c3d", "TESTBPI.c3d",
                           "TESTCPI.c3d", "TESTDPI.c3d"}) {
    SCOPED_TRACE(name);
    const MocapRecording r = ReadC3d(C3d(name));
    EXPECT_DOUBLE_EQ(r.rate_hz, 50.0);
    // Integer and float storage differ only by float rounding of int16 * scale.
    ExpectSameRecording(ref, r, 2e-7, name, &max_diff);
    const int rft1 = *r.MarkerIndex("RFT1");
    const Eigen::Vector3d p = r.positions_mm[100].col(rft1);  // frame 101
    EXPECT_NEAR(p.x(), 250.667, 5e-4);
    EXPECT_NEAR(p.y(), 227.250, 5e-4);
    EXPECT_NEAR(p.z(), 35.333, 5e-4);
  }
  std::cout << "max |difference| between the nine encodings: " << max_diff << " mm\n";
}

TEST(C3d, IndependentNumpyDecodeOfRawPointBlock) {
  HANDPOSE_REQUIRE_FIXTURES();
  HANDPOSE_REQUIRE_PYTHON_MODULE("numpy");
  TempDir tmp;
  // numpy reads the header words and the point block itself (np.fromfile at the
  // header's data-start offset); the C++ reader is not involved.
  const char* script = R"PY(
import sys, numpy as np
path, dtype = sys.argv[1], sys.argv[2]
end = '>' if dtype[0] == '>' else '<'
hdr = np.fromfile(path, dtype=end + 'u2', count=256)
npts, analog, first, last, dstart = int(hdr[1]), int(hdr[2]), int(hdr[3]), int(hdr[4]), int(hdr[8])
scale = float(np.frombuffer(hdr[6:8].tobytes(), dtype=end + 'f4')[0])
nf = last - first + 1
words = npts * 4 + analog
a = np.fromfile(path, dtype=dtype, offset=(dstart - 1) * 512, count=nf * words).reshape(nf, words)
p = a[:, :npts * 4].reshape(nf, npts, 4).astype(np.float64)
if dtype[1] == 'i': p[:, :, :3] *= scale
bad = (p[:, :, 3] < 0) | np.all(p[:, :, :3] == 0, axis=2)
p[bad, :3] = np.nan
print(nf, npts)
np.savetxt(sys.stdout, p[:, :, :3].reshape(-1, 3), fmt='%.17g')
)PY";
  handpose::testing::WriteText(tmp / "decode.py", script);
  for (auto [name, dtype] : {std::pair{"Eb015pr.c3d", "<f4"}, std::pair{"Eb015si.c3d", ">i2"}}) {
    SCOPED_TRACE(name);
    auto res = handpose::testing::RunProcess(
        {handpose::testing::DebianPython(), (tmp / "decode.py").string(), C3d(name).string(), dtype});
    ASSERT_EQ(res.exit_code, 0) << res.err;
    std::istringstream in(res.out);
    int nf = 0, np = 0;
    in >> nf >> np;
    const MocapRecording r = ReadC3d(C3d(name));
    ASSERT_EQ(nf, r.num_frames());
    ASSERT_EQ(np, r.num_markers());
    int compared = 0;
    for (int f = 0; f < nf; ++f)
      for (int m = 0; m < np; ++m) {
        std::string sx, sy, sz;
        in >> sx >> sy >> sz;
        const bool gap = sx == "nan";
        ASSERT_EQ(gap, !r.visible(f, m)) << "frame " << f << " marker " << m;
        if (gap) continue;
        const double v[3] = {std::stod(sx), std::stod(sy), std::stod(sz)};
        for (int k = 0; k < 3; ++k) ASSERT_NEAR(r.positions_mm[f](k, m), v[k], 1e-9 * std::max(1.0, std::abs(v[k])));
        ++compared;
      }
    EXPECT_GT(compared, 11000);
  }
}

TEST(C3d, HandDecodedFloatFromRawBytesMatchesMetreConversion) {
  HANDPOSE_REQUIRE_FIXTURES();
  // BKIN stores Right_Hand in metres as Intel floats; decode frame 0, x by memcpy.
  const std::string b = Slurp(C3d("BKINtechnologies.c3d"));
  const std::size_t data = (static_cast<std::size_t>(GetLe16(b, 16)) - 1) * 512;
  float x_m = 0;
  static_assert(std::endian::native == std::endian::little);
  std::memcpy(&x_m, b.data() + data, 4);
  const MocapRecording r = ReadC3d(C3d("BKINtechnologies.c3d"));
  EXPECT_EQ(r.metadata.source_point_units, "m");
  EXPECT_EQ(r.marker_labels, (std::vector<std::string>{"Right_Hand", "Left_Hand"}));
  EXPECT_EQ(r.num_frames(), 5065);
  EXPECT_DOUBLE_EQ(r.rate_hz, 1000.0);
  ASSERT_TRUE(r.visible(0, 0));
  EXPECT_DOUBLE_EQ(r.positions_mm[0](0, 0), static_cast<double>(x_m) * 1000.0);
  EXPECT_GT(std::abs(r.positions_mm[0](0, 0)), 1.0);  // a hand position, not a zero
  EXPECT_EQ(r.metadata.software_version, "Dexterit-E 2.2.4");
}

TEST(C3d, ViconNexusAndWorkstationSpotValues) {
  HANDPOSE_REQUIRE_FIXTURES();
  {
    const MocapRecording r = ReadC3d(C3d("PiG_Calibration-FlatFoot-One.c3d"));
    EXPECT_EQ(r.num_frames(), 1);
    EXPECT_EQ(r.first_frame, 140);
    EXPECT_DOUBLE_EQ(r.rate_hz, 100.0);
    EXPECT_EQ(r.num_markers() + static_cast<int>(r.model_outputs.size()), 138);
    EXPECT_TRUE(r.MarkerIndex("LFIN") && r.MarkerIndex("RFIN"));
    const MocapChannel* ang = r.FindOutput("LKneeAngles");
    ASSERT_NE(ang, nullptr);
    EXPECT_EQ(ang->units[0], "deg");
    EXPECT_EQ(r.metadata.manufacturer, "Vicon");
    EXPECT_EQ(r.metadata.software, "Vicon Nexus");
    EXPECT_EQ(r.metadata.software_version, "1.4.116.45512");
    EXPECT_EQ(r.metadata.subject, "ANTO_M");
    EXPECT_EQ(r.metadata.analog_channels, 38);
  }
  {
    const MocapRecording r = ReadC3d(C3d("PiG_Motion3_FF_N18.c3d"));
    EXPECT_EQ(r.first_frame, 725);
    EXPECT_EQ(r.num_frames(), 1017 - 725 + 1);
    EXPECT_EQ(r.num_markers() + static_cast<int>(r.model_outputs.size()), 92);
    ASSERT_NE(r.FindOutput("LAnklePower"), nullptr);
    EXPECT_EQ(r.FindOutput("LAnklePower")->units[0], "W");
  }
  {
    const MocapRecording r = ReadC3d(C3d("FunctionalStatic.c3d"));  // DEC float
    EXPECT_EQ(r.first_frame, 16);
    EXPECT_EQ(r.num_frames(), 670 - 16 + 1);
    EXPECT_DOUBLE_EQ(r.rate_hz, 120.0);
    EXPECT_EQ(r.num_markers() + static_cast<int>(r.model_outputs.size()), 116);
    EXPECT_EQ(r.metadata.software, "Vicon Workstation");
    // LFIN is labelled but never tracked: every sample is (0,0,0) with the residual
    // float 65535 (the word 0xFFFF, i.e. -1, stored unsigned).
    ASSERT_TRUE(r.MarkerIndex("LFIN"));
    EXPECT_EQ((r.visible.col(*r.MarkerIndex("LFIN"))).count(), 0);
    EXPECT_GT(r.repairs.Count("c3d.residual_negative_missing"), 0);
    EXPECT_EQ(r.repairs.Count("c3d.zero_position_missing"), 0);
    // Lab-scale coordinates: decoding errors in VAX floats give absurd magnitudes.
    const int lasi = *r.MarkerIndex("LASI");
    EXPECT_EQ(r.visible.col(lasi).count(), r.num_frames());
    for (int f = 0; f < r.num_frames(); ++f) {
      EXPECT_LT(r.positions_mm[f].col(lasi).norm(), 5000.0);
      EXPECT_GT(r.positions_mm[f](2, lasi), 500.0);  // a pelvis marker above the floor
      EXPECT_LT(r.positions_mm[f](2, lasi), 1500.0);
    }
  }
  {
    const MocapRecording r = ReadC3d(C3d("parameterOverflow.c3d"));
    EXPECT_EQ(r.num_frames(), 101);
    EXPECT_EQ(r.num_markers() + static_cast<int>(r.model_outputs.size()), 142);
    EXPECT_GT(r.repairs.Count("c3d.parameter_beyond_section"), 0) << r.repairs.Summary();
  }
  {
    const MocapRecording r = ReadC3d(C3d("shd01.c3d"));
    EXPECT_EQ(r.metadata.subject, "AbcdeFghijk");
    EXPECT_EQ(r.first_frame, 91);
    EXPECT_EQ(r.num_frames(), 237);
    EXPECT_DOUBLE_EQ(r.rate_hz, 250.0);
    EXPECT_EQ(r.num_markers(), 27);
    for (const char* m : {"RFIN", "RWRA", "RWRB"}) EXPECT_TRUE(r.MarkerIndex(m)) << m;
  }
  {
    const MocapRecording r = ReadC3d(C3d("Sample_Static.c3d"));
    EXPECT_EQ(r.num_frames(), 275);
    const int m = *r.MarkerIndex("LFHD");
    EXPECT_NEAR(r.positions_mm[0](0, m), 174.5749, 1e-4);
    EXPECT_NEAR(r.positions_mm[0](1, m), 324.5130, 1e-4);
    EXPECT_NEAR(r.positions_mm[0](2, m), 1728.9440, 1e-4);
  }
  {
    const MocapRecording r = ReadC3d(C3d("Movement_trial.c3d"));
    EXPECT_EQ(r.first_frame, 695);
    EXPECT_EQ(r.num_frames(), 323);
    EXPECT_DOUBLE_EQ(r.rate_hz, 120.0);
    EXPECT_EQ(r.metadata.subject, "Test");
    EXPECT_EQ(r.metadata.software_version, "2.6.1.101432h");
    const MocapChannel* a = r.FindOutput("LAnkleAngles");
    ASSERT_NE(a, nullptr);
    // SOURCES.md quotes the CSV's 6-digit values; the C3D floats differ from them by
    // up to 6e-5 deg (see AgreesWithViconCsvExportOfTheSameTrial).
    EXPECT_NEAR(a->values(0, 0), 17.7944, 1e-4);
    EXPECT_NEAR(a->values(0, 1), 8.80793, 1e-4);
    EXPECT_NEAR(a->values(0, 2), -32.9974, 1e-4);
    ASSERT_NE(r.FindOutput("CentreOfMass"), nullptr);  // POINT:MODELED_MARKERS
    EXPECT_EQ(r.FindOutput("CentreOfMass")->units[0], "mm");
  }
}

// Half a unit in the last printed digit of Nexus's 6-significant-digit output.
double SixDigitTolerance(double v) {
  if (v == 0) return 1e-9;
  return 0.5 * std::pow(10.0, std::floor(std::log10(std::abs(v))) - 5) * 1.0001 + 1e-9;
}

TEST(C3d, AgreesWithViconCsvExportOfTheSameTrial) {
  HANDPOSE_REQUIRE_FIXTURES();
  const fs::path csv_dir = handpose::testing::FixturesDir() / "vicon-csv";
  {
    // Legacy trajectories CSV: coordinates printed to ~10 digits from floats.
    const MocapRecording c = ReadC3d(C3d("Sample_Static.c3d"));
    const MocapRecording v = ReadViconCsv(csv_dir / "Sample_Static.csv");
    ASSERT_EQ(v.num_frames(), c.num_frames());
    EXPECT_EQ(v.first_frame, c.first_frame);
    EXPECT_DOUBLE_EQ(v.rate_hz, c.rate_hz);
    ASSERT_GT(v.num_markers(), 30);
    std::int64_t compared = 0, gaps = 0;
    for (int mv = 0; mv < v.num_markers(); ++mv) {
      // Nexus 1.x exported model outputs (angles, ...) as trajectories too.
      auto mc = c.MarkerIndex(v.marker_labels[mv]);
      const MocapChannel* out = c.FindOutput(v.marker_labels[mv]);
      ASSERT_TRUE(mc || out) << v.marker_labels[mv];
      for (int f = 0; f < v.num_frames(); ++f) {
        const Eigen::Vector3d cp = mc ? Eigen::Vector3d(c.positions_mm[f].col(*mc)) : Eigen::Vector3d(out->values.row(f).transpose());
        ASSERT_EQ(v.visible(f, mv), cp.allFinite()) << v.marker_labels[mv] << " frame " << f;
        if (!v.visible(f, mv)) {
          ++gaps;
          continue;
        }
        for (int k = 0; k < 3; ++k) {
          const double x = v.positions_mm[f](k, mv);
          ASSERT_NEAR(cp(k), x, 1e-6 * std::abs(x) + 1e-6) << v.marker_labels[mv] << " frame " << f;
        }
        ++compared;
      }
    }
    EXPECT_GT(compared, 10000);
    std::cout << "Sample_Static: " << compared << " samples agree, " << gaps << " gaps in both\n";
  }
  {
    // Modern Model Outputs CSV (6 significant digits) vs the C3D's model-output points.
    const MocapRecording c = ReadC3d(C3d("Movement_trial.c3d"));
    const MocapRecording v = ReadViconCsv(csv_dir / "Movement_trial.csv");
    ASSERT_EQ(v.num_frames(), c.num_frames());
    EXPECT_EQ(v.first_frame, 695);
    EXPECT_EQ(v.metadata.subject, "Test");
    // This pair does NOT agree to print precision: the C3D floats differ from the
    // 6-digit CSV by up to 5e-4 deg on angles (LAnkleAngles X: 17.794338 vs
    // 17.7944), so the export came from a slightly different processing pass. The
    // tolerance is print precision plus 2e-4 of the channel's range; gaps must match exactly.
    int channels = 0;
    std::int64_t compared = 0, gaps = 0, beyond_print = 0;
    double worst_deg = 0;
    for (const auto& ch : v.model_outputs) {
      if (ch.components.size() != 3) continue;  // segments (RX..SZ) are not C3D points
      const MocapChannel* cc = c.FindOutput(ch.name);
      if (!cc) continue;
      ++channels;
      for (int k = 0; k < 3; ++k) {
        double range = 0;
        for (int f = 0; f < v.num_frames(); ++f)
          if (!std::isnan(ch.values(f, k))) range = std::max(range, std::abs(ch.values(f, k)));
        for (int f = 0; f < v.num_frames(); ++f) {
          const double x = ch.values(f, k);
          ASSERT_EQ(std::isnan(x), std::isnan(cc->values(f, k))) << ch.name << " frame " << f;
          if (std::isnan(x)) {
            ++gaps;
            continue;
          }
          const double d = std::abs(cc->values(f, k) - x);
          if (d > SixDigitTolerance(x)) ++beyond_print;
          if (ch.units[k] == "deg") worst_deg = std::max(worst_deg, d);
          ASSERT_LE(d, SixDigitTolerance(x) + 2e-4 * range) << ch.name << " frame " << f << " comp " << k;
          ++compared;
        }
      }
    }
    EXPECT_GE(channels, 40);
    EXPECT_LT(worst_deg, 1e-3);
    std::cout << "Movement_trial: " << channels << " model outputs, " << compared << " values, " << beyond_print
              << " beyond 6-digit print precision, worst angle difference " << worst_deg << " deg, " << gaps
              << " gaps in both\n";
  }
}

TEST(C3d, CountsTheThreeWaysOfMarkingAMissingMarker) {
  HANDPOSE_REQUIRE_FIXTURES();
  TempDir tmp;
  const MocapRecording base = ReadC3d(C3d("Eb015pr.c3d"));
  const std::int64_t neg = base.repairs.Count("c3d.residual_negative_missing");
  EXPECT_GT(neg, 0);
  std::string b = Slurp(C3d("Eb015pr.c3d"));
  const std::size_t data = (static_cast<std::size_t>(GetLe16(b, 16)) - 1) * 512;
  const std::size_t frame_bytes = (26 * 4 + 64) * 4;
  const int m0 = *base.MarkerIndex("RFT1");
  ASSERT_TRUE(base.visible(10, m0) && base.visible(11, m0));
  const float nan = std::numeric_limits<float>::quiet_NaN();
  std::memcpy(&b[data + 10 * frame_bytes + static_cast<std::size_t>(m0) * 16 + 4], &nan, 4);  // y of frame 10
  const float zero = 0.0f;
  for (int k = 0; k < 3; ++k) std::memcpy(&b[data + 11 * frame_bytes + static_cast<std::size_t>(m0) * 16 + 4 * k], &zero, 4);
  Spit(tmp / "m.c3d", b);
  const MocapRecording r = ReadC3d(tmp / "m.c3d");
  EXPECT_FALSE(r.visible(10, m0));
  EXPECT_FALSE(r.visible(11, m0));
  EXPECT_TRUE(r.positions_mm[10].col(m0).array().isNaN().all());
  EXPECT_TRUE(r.positions_mm[11].col(m0).array().isNaN().all());
  EXPECT_EQ(r.repairs.Count("c3d.nonfinite_coordinate_missing"), 1);
  EXPECT_EQ(r.repairs.Count("c3d.zero_position_missing"), base.repairs.Count("c3d.zero_position_missing") + 1);
  EXPECT_EQ(r.repairs.Count("c3d.residual_negative_missing"), neg);
  r.CheckInvariants("m.c3d");
}

TEST(C3d, MalformedCopiesGiveClearErrors) {
  HANDPOSE_REQUIRE_FIXTURES();
  TempDir tmp;
  const std::string good = Slurp(C3d("Eb015pr.c3d"));
  const fs::path p = tmp / "bad.c3d";
  auto read = [&] { (void)ReadC3d(p); };
  for (std::size_t cut : {std::size_t{0}, std::size_t{100}, std::size_t{515}, std::size_t{2000}, std::size_t{5100},
                          good.size() / 2, good.size() - 700}) {
    SCOPED_TRACE(cut);
    Spit(p, good.substr(0, cut));
    ExpectInputError(read, {p.string()});
  }
  Spit(p, good.substr(0, 100));
  ExpectInputError(read, {"header"});
  Spit(p, good.substr(0, 2000));
  ExpectInputError(read, {"parameter"});
  Spit(p, good.substr(0, good.size() / 2));
  ExpectInputError(read, {"point data", "truncated"});

  std::string b = good;
  b[1] = 0x51;
  Spit(p, b);
  ExpectInputError(read, {"C3D key", "0x50", "0x51"});
  b = good.substr(0, 30 * 512);
  b[0] = static_cast<char>(200);
  Spit(p, b);
  ExpectInputError(read, {"parameter block pointer", "block 200"});
  b = good;
  PutLe16(b, 16, 5000);
  Spit(p, b);
  ExpectInputError(read, {"data start", "block 5000"});

  b = good.substr(0, 10 * 512);  // header and parameters only
  const ParamLoc labels = FindParam(b, "POINT", "LABELS");
  PutLe16(b, labels.offset_field, 32000);  // next record past the end of the file
  Spit(p, b);
  ExpectInputError(read, {"parameter POINT:LABELS", "offset to next"});

  b = good;
  const ParamLoc frames = FindParam(b, "POINT", "FRAMES");
  PutLe16(b, frames.data, 0);
  PutLe16(b, 8, 0);  // header last frame
  Spit(p, b);
  ExpectInputError(read, {"at least one frame"});

  // A label count below the point count: named by index, counted.
  b = good;
  ASSERT_EQ(labels.dims, FindParam(b, "POINT", "LABELS").dims);
  ASSERT_EQ(static_cast<unsigned char>(b[labels.dims + 2]), 48);
  b[labels.dims + 2] = 20;
  Spit(p, b);
  const MocapRecording r = ReadC3d(p);
  EXPECT_EQ(r.repairs.Count("c3d.labels_missing"), 6);
  EXPECT_EQ(r.marker_labels[20], "POINT21");
  EXPECT_EQ(r.marker_labels[19], "LTH2");
}

TEST(C3d, KnownRealFileQuirksAreRepairedAndCounted) {
  HANDPOSE_REQUIRE_FIXTURES();
  TempDir tmp;
  const fs::path p = tmp / "q.c3d";
  const std::string good = Slurp(C3d("Eb015pr.c3d"));
  const MocapRecording ref = ReadC3d(C3d("Eb015pr.c3d"));
  {
    // Missing ANALOG:LABELS and ANALOG:RATE (renamed in place): the analog block is still skipped right.
    std::string b = good;
    b[FindParam(b, "ANALOG", "LABELS").record + 2] = 'X';
    b[FindParam(b, "ANALOG", "RATE").record + 2] = 'X';
    Spit(p, b);
    const MocapRecording r = ReadC3d(p);
    EXPECT_EQ(r.repairs.Count("c3d.analog_labels_missing"), 1);
    EXPECT_EQ(r.repairs.Count("c3d.analog_rate_missing"), 1);
    EXPECT_DOUBLE_EQ(r.metadata.analog_rate_hz, 200.0);  // 4 samples per frame x 50 Hz
    ExpectSameRecording(ref, r, 0.0, "no analog labels/rate");
  }
  {
    // Two leading blocks of zeros before the header.
    Spit(p, std::string(1024, '\0') + good);
    const MocapRecording r = ReadC3d(p);
    EXPECT_EQ(r.repairs.Count("c3d.leading_zero_blocks"), 2);
    ExpectSameRecording(ref, r, 0.0, "leading zeros");
  }
  {
    // "Offset to next" pointing into the data section (inside the file): the chain stops, counted.
    std::string b = good;
    const ParamLoc last_point = FindParam(b, "ANALOG", "USED");
    const std::size_t data = (static_cast<std::size_t>(GetLe16(b, 16)) - 1) * 512;
    PutLe16(b, last_point.offset_field, static_cast<int>(data + 8 - last_point.offset_field));
    Spit(p, b);
    const MocapRecording r = ReadC3d(p);
    EXPECT_EQ(r.repairs.Count("c3d.parameter_chain_unterminated"), 1) << r.repairs.Summary();
    EXPECT_EQ(r.num_frames(), 450);
  }
  {
    // Header frame count disagrees with POINT:FRAMES stored as a float.
    std::string b = good;
    PutLe16(b, 8, 400);
    Spit(p, b);
    const MocapRecording r = ReadC3d(p);
    EXPECT_EQ(r.num_frames(), 450);
    EXPECT_EQ(r.repairs.Count("c3d.frames_from_point_frames"), 1);
  }
}

MocapRecording Synthetic(int frames, int markers, std::uint64_t seed) {
  std::vector<std::string> labels;
  for (int m = 0; m < markers; ++m) labels.push_back("M" + std::to_string(m));
  MocapRecording rec = MakeEmptyRecording(frames, labels, 120.0);
  rec.first_frame = 7;
  rec.metadata.subject = "P01";
  Rng rng(seed);
  for (int f = 0; f < frames; ++f)
    for (int m = 0; m < markers; ++m) {
      if (rng.Uniform(0.0, 1.0) < 0.1) continue;  // gap
      rec.positions_mm[f].col(m) = Eigen::Vector3d(rng.Uniform(-900, 900), rng.Uniform(-900, 900), rng.Uniform(0, 1800));
      rec.visible(f, m) = true;
      rec.residual_mm(f, m) = std::round(rng.Uniform(0, 2.5) * 10) / 10;
    }
  MocapChannel ang{"RWristAngles", {"X", "Y", "Z"}, {"deg", "deg", "deg"}, Eigen::MatrixXd::Zero(frames, 3)};
  MocapChannel frc{"RHandForce", {"X", "Y", "Z"}, {"N/kg", "N/kg", "N/kg"}, Eigen::MatrixXd::Zero(frames, 3)};
  for (int f = 0; f < frames; ++f) {
    ang.values.row(f) = Eigen::RowVector3d(rng.Uniform(-90, 90), rng.Uniform(-30, 30), rng.Uniform(-180, 180));
    frc.values.row(f) = Eigen::RowVector3d(rng.Uniform(-5, 5), rng.Uniform(-5, 5), rng.Uniform(-5, 5));
  }
  ang.values.row(3).setConstant(std::numeric_limits<double>::quiet_NaN());
  rec.model_outputs = {ang, frc};
  return rec;
}

TEST(C3d, WriterRoundTripsFloatAndIntegerStorage) {
  TempDir tmp;
  const MocapRecording rec = Synthetic(50, 300, 11);  // 300 points: LABELS + LABELS2
  WriteC3d(tmp / "f.c3d", rec);
  const MocapRecording f = ReadC3d(tmp / "f.c3d");
  ExpectSameRecording(rec, f, 1e-7, "float");
  EXPECT_EQ(f.first_frame, 7);
  EXPECT_DOUBLE_EQ(f.rate_hz, 120.0);
  EXPECT_EQ(f.metadata.manufacturer, "handpose");
  EXPECT_EQ(f.metadata.subject, "P01");
  ASSERT_EQ(f.model_outputs.size(), 2u);
  EXPECT_EQ(f.model_outputs[0].name, "RWristAngles");
  EXPECT_EQ(f.model_outputs[0].units[0], "deg");
  EXPECT_EQ(f.model_outputs[1].units[0], "N/kg");
  EXPECT_TRUE(f.model_outputs[0].values.row(3).array().isNaN().all());
  EXPECT_NEAR(f.model_outputs[0].values(5, 1), rec.model_outputs[0].values(5, 1), 1e-5);
  for (int fr = 0; fr < rec.num_frames(); ++fr)
    for (int m = 0; m < rec.num_markers(); ++m)
      if (rec.visible(fr, m)) {
        ASSERT_NEAR(f.residual_mm(fr, m), rec.residual_mm(fr, m), 0.05 + 1e-9);
      }

  WriteC3d(tmp / "i.c3d", rec, C3dWriteOptions{.integer_storage = true, .scale = 0.0, .software_version = "1"});
  const MocapRecording i = ReadC3d(tmp / "i.c3d");
  const double scale = 1800.0 / 32000.0;  // auto scale: largest |value| / 32000
  ASSERT_EQ(i.visible.count(), rec.visible.count());
  for (int fr = 0; fr < rec.num_frames(); ++fr)
    for (int m = 0; m < rec.num_markers(); ++m)
      if (rec.visible(fr, m)) {
        for (int k = 0; k < 3; ++k) ASSERT_NEAR(i.positions_mm[fr](k, m), rec.positions_mm[fr](k, m), 0.5 * scale + 1e-6);
      }
  // The writer's output, read by numpy independently of ReadC3d.
  HANDPOSE_REQUIRE_PYTHON_MODULE("numpy");
  const std::string script =
      "import numpy as np,sys\n"
      "h=np.fromfile(sys.argv[1],dtype='<u2',count=256)\n"
      "n=int(h[1]);a=np.fromfile(sys.argv[1],dtype='<f4',offset=(int(h[8])-1)*512,count=50*n*4).reshape(50,n,4)\n"
      "print(n, a[4,1,0], a[4,1,1], a[4,1,2], a[4,1,3])\n";
  handpose::testing::WriteText(tmp / "w.py", script);
  auto res = handpose::testing::RunProcess({handpose::testing::DebianPython(), (tmp / "w.py").string(), (tmp / "f.c3d").string()});
  ASSERT_EQ(res.exit_code, 0) << res.err;
  std::istringstream in(res.out);
  double n = 0, x = 0, y = 0, z = 0, w = 0;
  in >> n >> x >> y >> z >> w;
  EXPECT_EQ(n, 302);
  if (rec.visible(4, 1)) {
    EXPECT_NEAR(x, rec.positions_mm[4](0, 1), 1e-4);
    EXPECT_NEAR(z, rec.positions_mm[4](2, 1), 1e-4);
    EXPECT_NEAR(w * 0.1, rec.residual_mm(4, 1), 0.05 + 1e-9);
  } else {
    EXPECT_EQ(w, -1);
  }
}

TEST(C3d, MoreThan65535FramesViaTrialFieldsPointFramesOrFileSize) {
  TempDir tmp;
  const int n = 70000;
  MocapRecording rec = MakeEmptyRecording(n, {"RFIN"}, 1000.0);
  for (int f = 0; f < n; ++f) {
    rec.positions_mm[f].col(0) = Eigen::Vector3d(f * 0.01, 1.0, 2.0);
    rec.visible(f, 0) = true;
  }
  WriteC3d(tmp / "long.c3d", rec);
  MocapRecording r = ReadC3d(tmp / "long.c3d");
  ASSERT_EQ(r.num_frames(), n);
  EXPECT_NEAR(r.positions_mm[n - 1](0, 0), (n - 1) * 0.01, 1e-3);
  std::string b = Slurp(tmp / "long.c3d");
  EXPECT_EQ(GetLe16(b, 8), 65535);  // header word 5 saturates
  b[FindParam(b, "TRIAL", "ACTUAL_START_FIELD").record + 2] = 'X';
  b[FindParam(b, "TRIAL", "ACTUAL_END_FIELD").record + 2] = 'X';
  Spit(tmp / "pf.c3d", b);
  r = ReadC3d(tmp / "pf.c3d");  // POINT:FRAMES, a float here
  EXPECT_EQ(r.num_frames(), n);
  EXPECT_EQ(r.repairs.Count("c3d.frames_from_point_frames"), 1);
  b[FindParam(b, "POINT", "FRAMES").record + 2] = 'X';
  Spit(tmp / "fs.c3d", b);
  r = ReadC3d(tmp / "fs.c3d");
  EXPECT_EQ(r.num_frames(), n);
  EXPECT_EQ(r.repairs.Count("c3d.frames_from_file_size"), 1);
}

TEST(C3d, WriterRejectsBrokenRecordings) {
  TempDir tmp;
  MocapRecording rec = Synthetic(5, 3, 2);
  rec.visible(0, 0) = !rec.visible(0, 0);  // mask disagrees with the positions
  ExpectInputError([&] { WriteC3d(tmp / "x.c3d", rec); }, {"frame 0 marker M0"});
  rec = Synthetic(5, 3, 2);
  rec.model_outputs[0].components = {"RX", "RY"};
  rec.model_outputs[0].units = {"deg", "deg"};
  rec.model_outputs[0].values.conservativeResize(5, 2);
  ExpectInputError([&] { WriteC3d(tmp / "x.c3d", rec); }, {"RWristAngles", "3 components"});
  EXPECT_FALSE(fs::exists(tmp / "x.c3d"));
}

TEST(C3d, RandomCorruptionNeverCrashes) {
  HANDPOSE_REQUIRE_FIXTURES();
  TempDir tmp;
  const std::string good = Slurp(C3d("Eb015pi.c3d"));
  Rng rng(5);
  int errors = 0, reads = 0;
  for (int trial = 0; trial < 150; ++trial) {
    std::string b = good;
    const int flips = rng.UniformInt(1, 8);
    for (int k = 0; k < flips; ++k) {
      // Concentrate on the header and parameter section, where structure lives.
      const auto at = static_cast<std::size_t>(rng.UniformInt(0, 10 * 512 - 1));
      b[at] = static_cast<char>(rng.UniformInt(0, 255));
    }
    if (trial % 3 == 0) b.resize(static_cast<std::size_t>(rng.UniformInt(0, static_cast<int>(b.size()))));
    Spit(tmp / "c.c3d", b);
    try {
      const MocapRecording r = ReadC3d(tmp / "c.c3d");
      r.CheckInvariants("corrupt copy");
      ++reads;
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find("c.c3d"), std::string::npos) << e.what();
      ++errors;
    }
  }
  EXPECT_EQ(errors + reads, 150);
  EXPECT_GT(errors, 0);
}

}  // namespace HANDPOSE_TEST_FILE_ID
}  // namespace
}  // namespace handpose::io
