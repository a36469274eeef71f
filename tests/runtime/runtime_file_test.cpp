// Runtime-file container: CRC-32 against its published check value and Python's zlib,
// round trips, and every kind of damage (magic, truncation, version, checksum, random
// mutations with and without a repaired checksum) ends in a RuntimeError with a message.
#include <cstring>
#include <random>
#include <sstream>

#include <gtest/gtest.h>

#include "synthetic_model.hpp"
#include "handpose/runtime/runtime_file.hpp"
#include "testing/testing.hpp"

namespace handpose::runtime {
namespace {
namespace HANDPOSE_TEST_FILE_ID {

std::vector<unsigned char> ValidFile() { return Serialize(test::MakeModel(3, 50).ToFile()); }

void FixCrc(std::vector<unsigned char>* b) {
  if (b->size() < kHeaderBytes) return;
  std::uint32_t crc = Crc32(b->data(), kHeaderBytes - 4);
  crc = Crc32(b->data() + kHeaderBytes, b->size() - kHeaderBytes, crc);
  for (int i = 0; i < 4; ++i) (*b)[kHeaderBytes - 4 + i] = static_cast<unsigned char>(crc >> (8 * i));
}

Status ParseStatus(const std::vector<unsigned char>& b, std::string* message = nullptr) {
  try {
    const RuntimeFile f = Parse(b.data(), b.size(), "test.hprt");
    // A parsed file must also survive the schema check and a model build and a frame.
    auto model = std::make_shared<const EstimationModel>(EstimationModelData::FromFile(f));
    StreamingEstimator est(model);
    std::vector<double> pose(static_cast<std::size_t>(model->num_dofs()));
    const Contact c[2] = {{1, 5.0, 4.0}, {2, 6.0, 3.5}};
    est.Update(c, 2, pose.data());
    return Status::kOk;
  } catch (const RuntimeError& e) {
    if (message) *message = e.what();
    return e.status();
  }
}

TEST(RuntimeFile, Crc32MatchesCheckValueAndZlib) {
  const char* check = "123456789";
  EXPECT_EQ(Crc32(reinterpret_cast<const unsigned char*>(check), 9), 0xCBF43926u);
  HANDPOSE_REQUIRE_PYTHON_MODULE("zlib");
  testing::TempDir dir;
  const auto bytes = ValidFile();
  WriteRuntimeFile((dir / "m.hprt").string(), test::MakeModel(3, 50).ToFile());
  const auto r = testing::RunProcess(
      {testing::DebianPython(), "-c",
       "import sys,zlib,struct; b=open(sys.argv[1],'rb').read(); "
       "print(zlib.crc32(b[:28]+b[32:]) & 0xffffffff, struct.unpack('<I', b[28:32])[0])",
       (dir / "m.hprt").string()});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  std::istringstream in(r.out);
  std::uint64_t python_crc = 0, stored = 0;
  in >> python_crc >> stored;
  EXPECT_EQ(python_crc, stored);
  EXPECT_EQ(stored, static_cast<std::uint64_t>(bytes[28] | bytes[29] << 8 | bytes[30] << 16) |
                        (static_cast<std::uint64_t>(bytes[31]) << 24));
}

TEST(RuntimeFile, RoundTripsEveryDtype) {
  RuntimeFile f;
  f.kind = ModelKind::kGraspPrediction;
  f.Put("a/f64", std::vector<double>{1.5, -2.25, 1e-300, 3, 4, 5}, {2, 3});
  f.Put("b/f32", std::vector<float>{0.5f, -1.0f}, {2});
  f.Put("c/i64", std::vector<std::int64_t>{-7, 1LL << 40}, {2});
  f.Put("d/u8", std::vector<std::uint8_t>{0, 255, 7}, {3});
  f.Put("e/s", std::vector<std::string>{"", "thumb", std::string("a\0b", 3)});
  f.Put("f/scalar", std::vector<double>{42.0}, {});
  const auto bytes = Serialize(f);
  const RuntimeFile g = Parse(bytes.data(), bytes.size());
  EXPECT_EQ(g.kind, ModelKind::kGraspPrediction);
  EXPECT_EQ(g.Get("a/f64", DType::kF64, {2, 3}).f64, f.records.at("a/f64").f64);
  EXPECT_EQ(g.Get("b/f32", DType::kF32, {2}).f32, f.records.at("b/f32").f32);
  EXPECT_EQ(g.Get("c/i64", DType::kI64, {2}).i64, f.records.at("c/i64").i64);
  EXPECT_EQ(g.Get("d/u8", DType::kU8, {3}).u8, f.records.at("d/u8").u8);
  EXPECT_EQ(g.Get("e/s", DType::kStrings, {3}).strings, f.records.at("e/s").strings);
  EXPECT_EQ(g.Get("f/scalar", DType::kF64, {}).f64[0], 42.0);
  EXPECT_THROW(g.Get("a/f64", DType::kF32, {2, 3}), RuntimeError);
  EXPECT_THROW(g.Get("a/f64", DType::kF64, {3, 2}), RuntimeError);
  EXPECT_THROW(g.Get("missing", DType::kF64, {}), RuntimeError);
}

TEST(RuntimeFile, ValidEstimationFileLoads) {
  std::string msg;
  EXPECT_EQ(ParseStatus(ValidFile(), &msg), Status::kOk) << msg;
}

TEST(RuntimeFile, WrongMagicIsAFormatError) {
  auto b = ValidFile();
  b[1] = 'X';
  std::string msg;
  EXPECT_EQ(ParseStatus(b, &msg), Status::kFormat);
  EXPECT_NE(msg.find("test.hprt"), std::string::npos) << msg;
  EXPECT_NE(msg.find("magic"), std::string::npos) << msg;
  const std::vector<unsigned char> text = {'{', '"', 'a', '"', '}'};
  EXPECT_EQ(ParseStatus(text), Status::kFormat);
  EXPECT_EQ(ParseStatus({}), Status::kFormat);
}

TEST(RuntimeFile, EveryTruncationIsAnError) {
  const auto b = ValidFile();
  for (std::size_t len = 0; len < b.size(); len += (len < 200 ? 1 : 97)) {
    std::vector<unsigned char> cut(b.begin(), b.begin() + static_cast<std::ptrdiff_t>(len));
    const Status s = ParseStatus(cut);
    EXPECT_TRUE(s == Status::kTruncated || s == Status::kFormat) << "length " << len << ": " << StatusName(s);
    if (len >= kHeaderBytes) {
      EXPECT_EQ(s, Status::kTruncated) << "length " << len;
    }
  }
}

TEST(RuntimeFile, VersionFromTheFutureIsRefused) {
  auto b = ValidFile();
  b[8] = static_cast<unsigned char>(kFormatVersion + 1);
  FixCrc(&b);
  std::string msg;
  EXPECT_EQ(ParseStatus(b, &msg), Status::kVersion);
  EXPECT_NE(msg.find("version"), std::string::npos) << msg;
}

TEST(RuntimeFile, ChecksumMismatchIsDetected) {
  auto b = ValidFile();
  b[b.size() / 2] ^= 0x01;  // one bit inside a coefficient: structurally still valid
  std::string msg;
  EXPECT_EQ(ParseStatus(b, &msg), Status::kChecksum);
  EXPECT_NE(msg.find("crc32"), std::string::npos) << msg;
}

TEST(RuntimeFile, SchemaErrorsNameTheRecord) {
  EstimationModelData m = test::MakeModel(3, 50);
  m.coefficients(0, 0) = std::numeric_limits<double>::quiet_NaN();
  const auto bytes = Serialize(m.ToFile());
  std::string msg;
  EXPECT_EQ(ParseStatus(bytes, &msg), Status::kFormat);
  EXPECT_NE(msg.find("estimation/coefficients"), std::string::npos) << msg;
  RuntimeFile f = test::MakeModel(3, 50).ToFile();
  f.records.erase("labelling/points");
  EXPECT_EQ(ParseStatus(Serialize(f), &msg), Status::kFormat);
  EXPECT_NE(msg.find("labelling/points"), std::string::npos) << msg;
  f = test::MakeModel(3, 50).ToFile();
  f.kind = ModelKind::kGraspPrediction;
  EXPECT_EQ(ParseStatus(Serialize(f), &msg), Status::kKind);
}

// Random damage, half of it with the checksum repaired so the structural checks (sizes,
// shapes, names, dtypes, values) are reached too. Run under ASan in the sanitizer build.
TEST(RuntimeFile, FuzzedFilesNeverCrash) {
  const auto valid = ValidFile();
  std::mt19937_64 rng(12345);
  int accepted = 0, by_status[12] = {};
  for (int trial = 0; trial < 3000; ++trial) {
    auto b = valid;
    const int edits = 1 + static_cast<int>(rng() % 4);
    for (int e = 0; e < edits; ++e) {
      const std::size_t at = rng() % b.size();
      switch (rng() % 5) {
        case 0: b[at] ^= static_cast<unsigned char>(1u << (rng() % 8)); break;
        case 1: b[at] = static_cast<unsigned char>(rng()); break;
        case 2: b.resize(at); break;
        case 3: b.insert(b.begin() + static_cast<std::ptrdiff_t>(at), static_cast<unsigned char>(rng())); break;
        case 4: {  // a size-like field: overwrite 8 bytes with a large or small number
          const std::uint64_t v = (rng() % 2) ? rng() : rng() % 64;
          for (int i = 0; i < 8 && at + i < b.size(); ++i) b[at + i] = static_cast<unsigned char>(v >> (8 * i));
          break;
        }
      }
      if (b.empty()) break;
    }
    const bool repaired = trial % 2 == 0;
    if (repaired) FixCrc(&b);
    const Status s = ParseStatus(b);
    const int idx = -static_cast<int>(s);
    ASSERT_TRUE(s == Status::kOk || (idx >= 1 && idx <= 9)) << static_cast<int>(s);
    if (s == Status::kOk) {
      ++accepted;
      // Without a repaired CRC only an edit that changed nothing may pass.
      if (!repaired) {
        EXPECT_EQ(b, valid) << "trial " << trial;
      }
    }
    ++by_status[idx >= 0 && idx < 12 ? idx : 0];
  }
  EXPECT_LT(accepted, 1000);
  EXPECT_GT(by_status[-static_cast<int>(Status::kChecksum)], 300);
  EXPECT_GT(by_status[-static_cast<int>(Status::kFormat)] + by_status[-static_cast<int>(Status::kTruncated)], 1000);
}

TEST(RuntimeFile, MissingFileIsAnIoError) {
  try {
    ReadRuntimeFile("/nonexistent/model.hprt");
    FAIL();
  } catch (const RuntimeError& e) {
    EXPECT_EQ(e.status(), Status::kIo);
    EXPECT_NE(std::string(e.what()).find("/nonexistent/model.hprt"), std::string::npos);
  }
}

}  // namespace HANDPOSE_TEST_FILE_ID
}  // namespace
}  // namespace handpose::runtime
