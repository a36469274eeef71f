// The contract with Python users, checked by an independent reader and writer: Debian's h5py
// (tests/io/h5py_read_check.py) reads what H5Writer wrote, and H5Reader reads what h5py wrote.
#include <cstdint>
#include <limits>

#include <fmt/format.h>
#include <gtest/gtest.h>

#include "handpose/core/error.hpp"
#include "handpose/core/rng.hpp"
#include "handpose/io/h5_file.hpp"
#include "handpose/io/formats.hpp"
#include "testing/testing.hpp"

namespace handpose::io {
namespace {
namespace HANDPOSE_TEST_FILE_ID {

std::string Script() { return (testing::SourceDir() / "tests/io/h5py_read_check.py").string(); }
std::string Exact(double v) { return fmt::format("{:.17g}", v); }

TEST(H5Py, H5pyReadsWhatH5WriterWrote) {
  HANDPOSE_REQUIRE_PYTHON_MODULE("h5py");
  testing::TempDir tmp;
  const auto path = tmp / "session.h5";
  Rng rng(2024);
  constexpr int kN = 500;
  Eigen::MatrixXd touch(kN, 10);
  Eigen::Matrix<std::int8_t, Eigen::Dynamic, Eigen::Dynamic> contact(kN, 5);
  Eigen::MatrixXi contact_id(kN, 5);
  std::vector<double> time_s(kN);
  std::vector<std::int32_t> trial(kN);
  for (int r = 0; r < kN; ++r) {
    for (int c = 0; c < 10; ++c) touch(r, c) = rng.Uniform(-1.0, 12.0);
    for (int c = 0; c < 5; ++c) {
      contact(r, c) = static_cast<std::int8_t>(rng.Bernoulli(0.4));
      contact_id(r, c) = contact(r, c) ? rng.UniformInt(0, 100'000) : -1;
    }
    time_s[r] = 0.5 + r / 120.0;
    trial[r] = r / 100;
  }
  Eigen::MatrixXf big(20000, 10);
  for (Eigen::Index r = 0; r < big.rows(); ++r)
    for (Eigen::Index c = 0; c < big.cols(); ++c)
      big(r, c) = static_cast<float>(rng.Normal(3.0, 2.0));
  constexpr hsize_t kF = 60, kH = 32, kW = 32, kC = 3;
  std::vector<std::uint8_t> frames(kF * kH * kW * kC);
  for (hsize_t n = 0; n < kF; ++n)
    for (hsize_t h = 0; h < kH; ++h)
      for (hsize_t w = 0; w < kW; ++w)
        for (hsize_t c = 0; c < kC; ++c)
          frames[((n * kH + h) * kW + w) * kC + c] =
              static_cast<std::uint8_t>((n * 7 + h * 3 + w * 5 + c * 11) % 256);
  Eigen::MatrixXd rowcheck(2, 3);
  rowcheck << 1, 2, 3, 4, 5, 6;
  const std::vector<std::string> dof_names = {"thumb_cmc_flex", "Zeigefinger größe ✋", ""};

  Provenance prov;
  prov.tool = "handpose-sync";
  prov.command_line = "handpose-sync --out 'a b.h5'";
  prov.config_toml = "[sync]\nwindow_s = 4.0\nname = \"ü\"\n";
  prov.seed = std::numeric_limits<std::uint64_t>::max() - 1;
  prov.created_utc = "2024-05-01T12:00:00Z";
  prov.inputs = {{"/data/s01/touch.log", std::string(64, 'a')},
                 {"/data/s01/vicon.csv", std::string(64, 'b')}};

  {
    H5Writer w(path, kSessionFormat, kSessionFormatVersion);
    w.WriteProvenance(prov);
    w.WriteMatrix("touch_in", touch, "in");
    w.WriteMatrix("rowcheck", rowcheck);
    w.WriteMatrix("contact", contact);
    w.WriteMatrix("contact_id", contact_id);
    w.WriteVector("time_s", time_s, "s");
    w.WriteVector("trial", trial);
    w.WriteMatrix("big", big, "cm");
    w.WriteArray<std::uint8_t>("frames", frames.data(), {kF, kH, kW, kC});
    w.WriteStrings("dof_names", dof_names);
    w.WriteScalar("/sync/offset_s", -0.0421875, "s");
    w.SetAttr("/sync", "method", "xcorr");
    w.SetAttr("/sync", "n_pairs", 17);
    w.SetAttr("/sync", "margin", 0.375);
    w.WriteVector<std::int64_t>("int64_ext", {std::numeric_limits<std::int64_t>::min(), 0,
                                              std::numeric_limits<std::int64_t>::max()});
    w.WriteVector<std::uint64_t>("uint64_max", {std::numeric_limits<std::uint64_t>::max()});
    w.WriteMatrix("empty", Eigen::MatrixXd(0, 10), "in");
    w.Commit();
  }

  const std::vector<std::string> args = {
      testing::DebianPython(), Script(), "check", path.string(),
      fmt::format("n={}", kN),
      "touch_sum=" + Exact(touch.sum()),
      "touch_3_7=" + Exact(touch(3, 7)),
      "touch_last_0=" + Exact(touch(kN - 1, 0)),
      fmt::format("contact_sum={}", contact.cast<int>().sum()),
      fmt::format("contact_id_sum={}", contact_id.cast<std::int64_t>().sum()),
      fmt::format("contact_id_2_4={}", contact_id(2, 4)),
      fmt::format("trial_sum={}", Eigen::Map<const Eigen::VectorXi>(trial.data(), kN).sum()),
      "big_sum=" + Exact(big.cast<double>().sum()),
      "big_12345_6=" + Exact(big(12345, 6)),
      fmt::format("dof_names={}", fmt::join(dof_names, "|")),
      "offset_s=" + Exact(-0.0421875),
      "tool=" + prov.tool,
      "command_line=" + prov.command_line,
      "git_commit=" + prov.git_commit,
      "tool_version=" + prov.tool_version,
      "created_utc=" + prov.created_utc,
      fmt::format("seed={}", prov.seed),
      "config_toml=" + prov.config_toml,
      "input_paths=/data/s01/touch.log|/data/s01/vicon.csv",
      "input_sha256=" + std::string(64, 'a') + "|" + std::string(64, 'b'),
  };
  const auto result = testing::RunProcess(args);
  EXPECT_EQ(result.exit_code, 0) << result.out << result.err;
  EXPECT_NE(result.out.find("h5py check passed"), std::string::npos) << result.out << result.err;
  EXPECT_EQ(result.out.find("FAIL"), std::string::npos) << result.out;
}

TEST(H5Py, H5ReaderReadsWhatH5pyWrote) {
  HANDPOSE_REQUIRE_PYTHON_MODULE("h5py");
  testing::TempDir tmp;
  const auto path = tmp / "from_python.h5";
  const auto result =
      testing::RunProcess({testing::DebianPython(), Script(), "write", path.string()});
  ASSERT_EQ(result.exit_code, 0) << result.out << result.err;

  H5Reader r(path, kSessionFormat, kSessionFormatVersion);
  const Eigen::MatrixXf pose = r.ReadMatrixF("pose", 4, "rad");
  ASSERT_EQ(pose.rows(), 3);
  for (int i = 0; i < 12; ++i) EXPECT_EQ(pose(i / 4, i % 4), 0.5f * i);  // numpy C order.
  EXPECT_EQ(r.ReadMatrixD("pose", 4)(2, 3), 5.5);  // float32 widened to double.
  EXPECT_EQ(r.ReadStrings("fixed"), (std::vector<std::string>{"abc", "de"}));
  EXPECT_EQ(r.ReadStrings("vlen"), (std::vector<std::string>{"thumb", "Zeigefinger ✋"}));
  EXPECT_EQ(r.ReadVector<std::int16_t>("i16_be"), (std::vector<std::int16_t>{-300, 5, 32767}));
  EXPECT_EQ(r.ReadScalar("scalar"), 2.5);
  const Eigen::MatrixXd gz = r.ReadMatrixD("gz", 3);
  ASSERT_EQ(gz.rows(), 1000);
  for (int i = 0; i < 3000; i += 7) EXPECT_EQ(gz(i / 3, i % 3), i);
  EXPECT_EQ(r.ReadScalar("sync/offset_s"), 0.25);
  EXPECT_EQ(r.ReadAttrString("sync", "fixed_attr"), "abc");
  // numpy bools are an HDF5 enum: not silently accepted as numbers.
  EXPECT_THROW(r.ReadVector<std::int8_t>("bool"), InputError);
}

}  // namespace HANDPOSE_TEST_FILE_ID
}  // namespace
}  // namespace handpose::io
