// Round trips through H5Writer/H5Reader for every element type and shape, plus the storage
// layout (row-major order, chunking rule) checked with the raw HDF5 API.
#include "handpose/io/h5_file.hpp"

#include <H5Cpp.h>

#include <cstdint>
#include <limits>
#include <numeric>

#include <gtest/gtest.h>

#include "handpose/core/error.hpp"
#include "handpose/core/rng.hpp"
#include "testing/testing.hpp"

namespace handpose::io {
namespace {
namespace HANDPOSE_TEST_FILE_ID {

constexpr const char* kKind = "handpose.test";

template <typename T>
std::vector<T> Extremes() {
  using L = std::numeric_limits<T>;
  return {L::lowest(), T(0), T(1), L::max(), static_cast<T>(L::max() / 3)};
}

template <typename T>
void RoundTripVector(H5Writer& w, const std::string& name, std::vector<std::vector<T>>& keep) {
  keep.push_back(Extremes<T>());
  w.WriteVector<T>(name, keep.back(), "count");
}

TEST(H5File, RoundTripsEveryTypeAndShape) {
  testing::TempDir tmp;
  const auto path = tmp / "all.h5";
  Rng rng(11);
  Eigen::MatrixXd md(7, 3);
  for (Eigen::Index r = 0; r < md.rows(); ++r)
    for (Eigen::Index c = 0; c < md.cols(); ++c) md(r, c) = rng.Normal(0.0, 5.0);
  const Eigen::MatrixXf mf = (md * 0.5).cast<float>();
  Eigen::MatrixXi mi(4, 5);
  for (int i = 0; i < 20; ++i) mi(i / 5, i % 5) = i * 1000 - 7777;
  const Eigen::VectorXd vd = Eigen::VectorXd::LinSpaced(9, -1.0, 3.0);
  const std::vector<std::string> names = {"thumb", "", "größe ✋", "a/b,c\"d", "x y"};

  std::vector<std::vector<double>> kd;
  std::vector<std::vector<float>> kf;
  std::vector<std::vector<std::int8_t>> k8;
  std::vector<std::vector<std::uint8_t>> ku8;
  std::vector<std::vector<std::int16_t>> k16;
  std::vector<std::vector<std::uint16_t>> ku16;
  std::vector<std::vector<std::int32_t>> k32;
  std::vector<std::vector<std::uint32_t>> ku32;
  std::vector<std::vector<std::int64_t>> k64;
  std::vector<std::vector<std::uint64_t>> ku64;
  {
    H5Writer w(path, kKind, 3);
    w.WriteMatrix("md", md, "in");
    w.WriteMatrix("nested/deeper/mf", mf, "cm");
    w.WriteMatrix("mi", mi);
    w.WriteVector("vd", vd, "s");
    w.WriteScalar("/sync/offset_s", -0.125, "s");
    RoundTripVector(w, "v/double", kd);
    RoundTripVector(w, "v/float", kf);
    RoundTripVector(w, "v/int8", k8);
    RoundTripVector(w, "v/uint8", ku8);
    RoundTripVector(w, "v/int16", k16);
    RoundTripVector(w, "v/uint16", ku16);
    RoundTripVector(w, "v/int32", k32);
    RoundTripVector(w, "v/uint32", ku32);
    RoundTripVector(w, "v/int64", k64);
    RoundTripVector(w, "v/uint64", ku64);
    w.WriteStrings("names", names);
    w.WriteMatrix("empty_rows", Eigen::MatrixXd(0, 10), "in");
    w.WriteMatrix("empty_cols", Eigen::MatrixXd(5, 0));
    w.WriteVector<std::int32_t>("empty_vec", {});
    w.WriteStrings("empty_strings", {});
    const std::uint8_t cube[2 * 3 * 4] = {0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11,
                                          12, 13, 14, 15, 16, 17, 18, 19, 20, 21, 22, 250};
    w.WriteArray<std::uint8_t>("cube", cube, {2, 3, 4}, "count");
    w.SetAttr("/", "subject", "s07");
    w.SetAttr("/", "rate_hz", 120.5);
    w.SetAttr("/", "n_trials", 42);
    w.SetAttr("/", "big", std::int64_t{-9'000'000'000'000});
    w.SetAttr("/", "u_small", std::uint64_t{5});
    w.SetAttr("/", "u_big", std::numeric_limits<std::uint64_t>::max());
    w.SetAttr("md", "note", "first");
    w.SetAttr("md", "note", "replaced");  // Same key again replaces.
    w.SetAttr("/sync", "method", "xcorr");
    w.SetAttr("/made/by/attr", "k", 1);  // A missing object path becomes a group.
    EXPECT_EQ(w.path(), path);
    w.Commit();
  }

  H5Reader r(path, kKind, 3);
  EXPECT_EQ(r.format(), kKind);
  EXPECT_EQ(r.format_version(), 3);
  EXPECT_EQ(r.ReadMatrixD("md", 3, "in"), md);
  EXPECT_EQ(r.ReadMatrixF("/nested/deeper/mf", 3, "cm"), mf);
  EXPECT_EQ(r.ReadMatrixI("mi", 5), mi);
  const auto vd_back = r.ReadVector<double>("vd", 9, "s");
  ASSERT_EQ(vd_back.size(), 9u);
  for (int i = 0; i < 9; ++i) EXPECT_EQ(vd_back[i], vd[i]);
  EXPECT_EQ(r.ReadScalar("sync/offset_s", "s"), -0.125);
  EXPECT_EQ(r.ReadVector<double>("v/double"), kd[0]);
  EXPECT_EQ(r.ReadVector<float>("v/float"), kf[0]);
  EXPECT_EQ(r.ReadVector<std::int8_t>("v/int8"), k8[0]);
  EXPECT_EQ(r.ReadVector<std::uint8_t>("v/uint8"), ku8[0]);
  EXPECT_EQ(r.ReadVector<std::int16_t>("v/int16"), k16[0]);
  EXPECT_EQ(r.ReadVector<std::uint16_t>("v/uint16"), ku16[0]);
  EXPECT_EQ(r.ReadVector<std::int32_t>("v/int32"), k32[0]);
  EXPECT_EQ(r.ReadVector<std::uint32_t>("v/uint32"), ku32[0]);
  EXPECT_EQ(r.ReadVector<std::int64_t>("v/int64", -1, "count"), k64[0]);
  EXPECT_EQ(r.ReadVector<std::uint64_t>("v/uint64"), ku64[0]);
  // Widening within a class is allowed: the values are exact.
  const auto widened = r.ReadVector<std::int64_t>("v/uint16");
  EXPECT_EQ(widened.back(), static_cast<std::int64_t>(ku16[0].back()));
  EXPECT_EQ(r.ReadVector<double>("v/float")[4], static_cast<double>(kf[0][4]));

  EXPECT_EQ(r.ReadStrings("names"), names);
  const auto empty_rows = r.ReadMatrixD("empty_rows", 10, "in");
  EXPECT_EQ(empty_rows.rows(), 0);
  EXPECT_EQ(empty_rows.cols(), 10);
  const auto empty_cols = r.ReadMatrixD("empty_cols");
  EXPECT_EQ(empty_cols.rows(), 5);
  EXPECT_EQ(empty_cols.cols(), 0);
  EXPECT_TRUE(r.ReadVector<std::int32_t>("empty_vec", 0).empty());
  EXPECT_TRUE(r.ReadStrings("empty_strings").empty());
  EXPECT_EQ(r.Dims("empty_rows"), (H5Dims{0, 10}));

  const auto cube = r.ReadArray<std::uint8_t>("cube", {2, -1, 4}, "count");
  EXPECT_EQ(cube.dims, (H5Dims{2, 3, 4}));
  ASSERT_EQ(cube.data.size(), 24u);
  EXPECT_EQ(cube.data[1 * 12 + 2 * 4 + 3], 250);  // [1][2][3]: C order.
  EXPECT_EQ(cube.data[0 * 12 + 1 * 4 + 2], 6);

  EXPECT_EQ(r.ReadAttrString("/", "subject"), "s07");
  EXPECT_EQ(r.ReadAttrDouble("/", "rate_hz"), 120.5);
  EXPECT_EQ(r.ReadAttrInt("/", "n_trials"), 42);
  EXPECT_EQ(r.ReadAttrInt("/", "big"), -9'000'000'000'000);
  EXPECT_EQ(r.ReadAttrInt("/", "u_small"), 5);
  EXPECT_THROW(r.ReadAttrInt("/", "u_big"), InputError);  // Kept exact, as uint64: no wrap.
  EXPECT_EQ(r.ReadAttrString("md", "note"), "replaced");
  EXPECT_EQ(r.ReadAttrString("/sync", "method"), "xcorr");
  EXPECT_EQ(r.ReadAttrInt("made/by/attr", "k"), 1);
  EXPECT_EQ(r.ReadAttrInt("/", "format_version"), 3);
  EXPECT_TRUE(r.HasAttr("md", "units"));
  EXPECT_FALSE(r.HasAttr("mi", "units"));
  EXPECT_FALSE(r.HasAttr("no/such", "units"));
  EXPECT_EQ(r.Units("md"), "in");
  EXPECT_EQ(r.Units("mi"), "");

  EXPECT_TRUE(r.Has("sync"));
  EXPECT_TRUE(r.Has("/sync/offset_s"));
  EXPECT_TRUE(r.Has("nested/deeper"));
  EXPECT_FALSE(r.Has("nested/other/mf"));
  EXPECT_FALSE(r.Has("md/child"));  // Through a dataset.
  EXPECT_EQ(r.List("/v"), (std::vector<std::string>{"double", "float", "int16", "int32", "int64",
                                                    "int8", "uint16", "uint32", "uint64",
                                                    "uint8"}));
}

TEST(H5File, MatrixIsStoredRowMajor) {
  testing::TempDir tmp;
  const auto path = tmp / "rows.h5";
  Eigen::MatrixXd m(2, 3);
  m << 1, 2, 3, 4, 5, 6;
  {
    H5Writer w(path, kKind, 1);
    w.WriteMatrix("m", m);
    w.Commit();
  }
  // Raw HDF5, not our reader: the file must hold rows contiguously with dims (2, 3).
  H5::H5File f(path.string(), H5F_ACC_RDONLY);
  H5::DataSet ds = f.openDataSet("m");
  hsize_t dims[2] = {0, 0};
  ASSERT_EQ(ds.getSpace().getSimpleExtentDims(dims), 2);
  EXPECT_EQ(dims[0], 2u);
  EXPECT_EQ(dims[1], 3u);
  double raw[6] = {};
  ds.read(raw, H5::PredType::NATIVE_DOUBLE);
  for (int i = 0; i < 6; ++i) EXPECT_EQ(raw[i], i + 1.0);
  EXPECT_EQ(ds.getDataType().getSize(), 8u);
}

struct Layout {
  H5D_layout_t layout;
  std::vector<hsize_t> chunk;
  bool deflate = false;
  bool shuffle = false;
};

Layout LayoutOf(const std::filesystem::path& path, const std::string& name) {
  H5::H5File f(path.string(), H5F_ACC_RDONLY);
  const H5::DataSet ds = f.openDataSet(name);
  const H5::DSetCreatPropList props = ds.getCreatePlist();
  Layout out{props.getLayout(), {}};
  if (out.layout == H5D_CHUNKED) {
    out.chunk.resize(static_cast<std::size_t>(ds.getSpace().getSimpleExtentNdims()));
    props.getChunk(static_cast<int>(out.chunk.size()), out.chunk.data());
  }
  for (int i = 0; i < props.getNfilters(); ++i) {
    unsigned flags = 0;
    size_t n = 0;
    unsigned cd[8];
    char name_buf[64];
    unsigned config = 0;
    const H5Z_filter_t id = props.getFilter(i, flags, n, cd, sizeof(name_buf), name_buf, config);
    out.deflate |= id == H5Z_FILTER_DEFLATE;
    out.shuffle |= id == H5Z_FILTER_SHUFFLE;
  }
  return out;
}

TEST(H5File, LargeDatasetsAreChunkedAndCompressed) {
  testing::TempDir tmp;
  const auto path = tmp / "large.h5";
  constexpr int kRows = 100'000;
  Eigen::MatrixXd big(kRows, 10);
  for (int r = 0; r < kRows; ++r)
    for (int c = 0; c < 10; ++c) big(r, c) = 0.001 * r + c;  // Compressible: smooth columns.
  constexpr hsize_t kFrames = 200, kH = 64, kW = 64, kC = 3;
  std::vector<std::uint8_t> frames(kFrames * kH * kW * kC);
  for (std::size_t i = 0; i < frames.size(); ++i) frames[i] = static_cast<std::uint8_t>(i % 251);
  const Eigen::MatrixXd small = Eigen::MatrixXd::Constant(100, 10, 2.5);  // 8000 B.
  {
    H5Writer w(path, kKind, 1);
    w.WriteMatrix("big", big, "in");
    w.WriteArray<std::uint8_t>("frames", frames.data(), {kFrames, kH, kW, kC});
    w.WriteMatrix("small", small);
    w.Commit();
  }
  const Layout lb = LayoutOf(path, "big");
  EXPECT_EQ(lb.layout, H5D_CHUNKED);
  // Whole rows of 80 B, about 512 KiB a chunk.
  EXPECT_EQ(lb.chunk, (std::vector<hsize_t>{512 * 1024 / 80, 10}));
  EXPECT_TRUE(lb.deflate);
  EXPECT_TRUE(lb.shuffle);
  const Layout lf = LayoutOf(path, "frames");
  EXPECT_EQ(lf.layout, H5D_CHUNKED);
  EXPECT_EQ(lf.chunk, (std::vector<hsize_t>{512 * 1024 / (kH * kW * kC), kH, kW, kC}));
  EXPECT_EQ(LayoutOf(path, "small").layout, H5D_CONTIGUOUS);
  // Compression did something: 8 MB of doubles plus 2.4 MB of frames.
  EXPECT_LT(std::filesystem::file_size(path), 8'000'000u);

  H5Reader r(path, kKind, 1);
  EXPECT_EQ(r.ReadMatrixD("big", 10, "in"), big);
  const auto back = r.ReadArray<std::uint8_t>("frames", {-1, 64, 64, 3});
  EXPECT_EQ(back.data, frames);
  EXPECT_EQ(r.ReadMatrixD("small"), small);
}

TEST(H5File, ProvenanceRoundTrips) {
  testing::TempDir tmp;
  const auto path = tmp / "prov.h5";
  Provenance p;
  p.tool = "handpose-sync";
  p.command_line = "handpose-sync --config a.toml --out s.h5";
  p.config_toml = "[sync]\nmax_offset_s = 2.0\n# ünïcode\n" + std::string(100'000, '#') + "\n";
  p.seed = std::numeric_limits<std::uint64_t>::max() - 5;  // Beyond int64: stored as uint64.
  p.created_utc = "2024-05-01T12:00:00Z";
  testing::WriteText(tmp / "in1.csv", "a,b\n1,2\n");
  testing::WriteText(tmp / "in2.txt", "");
  p.AddInput(tmp / "in1.csv");
  p.AddInput(tmp / "in2.txt");
  {
    H5Writer w(path, kKind, 1);
    w.WriteProvenance(p);
    w.Commit();
  }
  H5Reader r(path, kKind, 1);
  const Provenance q = r.ReadProvenance();
  EXPECT_EQ(q.tool, p.tool);
  EXPECT_EQ(q.tool_version, p.tool_version);
  EXPECT_EQ(q.git_commit, p.git_commit);
  EXPECT_EQ(q.command_line, p.command_line);
  EXPECT_EQ(q.config_toml, p.config_toml);
  EXPECT_EQ(q.seed, p.seed);
  EXPECT_EQ(q.created_utc, p.created_utc);
  ASSERT_EQ(q.inputs.size(), 2u);
  for (int i = 0; i < 2; ++i) {
    EXPECT_EQ(q.inputs[i].path, p.inputs[i].path);
    EXPECT_EQ(q.inputs[i].sha256, p.inputs[i].sha256);
  }
  // sha256 of the empty file (FIPS 180-2 test vector), so the hashes are real hashes.
  EXPECT_EQ(q.inputs[1].sha256,
            "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
}

TEST(H5File, CommitReplacesAnExistingFileAndMovesWork) {
  testing::TempDir tmp;
  const auto path = tmp / "sub" / "replace.h5";
  for (int version : {1, 2}) {
    H5Writer w(path, kKind, version);
    H5Writer moved = std::move(w);
    moved.WriteVector<std::int32_t>("v", {version});
    moved.Commit();
  }
  H5Reader r(path, kKind, 2);
  EXPECT_EQ(r.format_version(), 2);
  EXPECT_EQ(r.ReadVector<std::int32_t>("v"), std::vector<std::int32_t>{2});
  // Only the final file remains: no temporaries left beside it.
  EXPECT_EQ(std::distance(std::filesystem::directory_iterator(path.parent_path()),
                          std::filesystem::directory_iterator()),
            1);
}

TEST(H5File, WriterRefusesMisuse) {
  testing::TempDir tmp;
  H5Writer w(tmp / "misuse.h5", kKind, 1);
  w.WriteVector<double>("x", {1.0});
  EXPECT_THROW(w.WriteVector<double>("x", {2.0}), Error);       // Written once.
  EXPECT_THROW(w.WriteVector<double>("x/child", {2.0}), Error);  // Parent is a dataset.
  EXPECT_THROW(w.WriteVector<double>("a//b", {2.0}), Error);     // Malformed path.
  EXPECT_THROW(w.WriteVector<double>("/", {2.0}), Error);
  EXPECT_THROW(w.WriteArray<double>("null", nullptr, {3}), Error);
  w.Commit();
  EXPECT_THROW(w.WriteVector<double>("late", {1.0}), Error);
}

}  // namespace HANDPOSE_TEST_FILE_ID
}  // namespace
}  // namespace handpose::io
