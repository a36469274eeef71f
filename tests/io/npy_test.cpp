#include "handpose/io/npy.hpp"

#include <gtest/gtest.h>

#include <cstdlib>
#include <sstream>

#include "handpose/core/error.hpp"
#include "handpose/eyetracking/gaze.hpp"
#include "testing/testing.hpp"

namespace handpose::io {
namespace {
namespace HANDPOSE_TEST_FILE_ID {

namespace fs = std::filesystem;

std::string Python(const std::string& script) {
  const auto r = testing::RunProcess({testing::DebianPython(), "-c", script});
  EXPECT_EQ(r.exit_code, 0) << r.err;
  return r.out;
}

// Whitespace-separated float.hex() values from Python -> doubles, exactly.
std::vector<double> ParseHexList(const std::string& text) {
  std::istringstream in(text);
  std::vector<double> out;
  std::string tok;
  while (in >> tok) out.push_back(std::strtod(tok.c_str(), nullptr));
  return out;
}

fs::path Vedb() { return testing::FixturesDir() / "gaze" / "pupil-core" / "vedb-test-recording"; }

TEST(Npy, WorldTimestampsFixture) {
  HANDPOSE_REQUIRE_FIXTURES();
  const NpyArray a = ReadNpy(Vedb() / "world_timestamps.npy");
  EXPECT_EQ(a.descr, "<f8");
  EXPECT_EQ(a.major_version, 1);
  EXPECT_FALSE(a.fortran_order);
  ASSERT_EQ(a.shape, std::vector<std::size_t>{504});
  ASSERT_EQ(a.size(), 504u);
  // SOURCES.md: Pupil time 2294.83 .. 2315.84 s.
  EXPECT_NEAR(a.values.front(), 2294.83, 0.005);
  EXPECT_NEAR(a.values.back(), 2315.84, 0.005);
  EXPECT_DOUBLE_EQ(a.values.front(), 2294.825315);
  EXPECT_DOUBLE_EQ(a.values.back(), 2315.836336);
}

TEST(Npy, GazeTimestampsFixture) {
  HANDPOSE_REQUIRE_FIXTURES();
  const auto t = ReadPupilTimestamps(Vedb() / "gaze_timestamps.npy");
  ASSERT_EQ(t.size(), 5160u);
  EXPECT_DOUBLE_EQ(t.front(), 2294.736721);
  EXPECT_DOUBLE_EQ(t.back(), 2315.849325);
  EXPECT_NEAR(t.back() - t.front(), 21.1, 0.05);
}

TEST(Npy, FixturesMatchNumpyBitForBit) {
  HANDPOSE_REQUIRE_FIXTURES();
  HANDPOSE_REQUIRE_PYTHON_MODULE("numpy");
  for (const char* leaf : {"world_timestamps.npy", "gaze_timestamps.npy"}) {
    const fs::path p = Vedb() / leaf;
    const auto ref = ParseHexList(Python("import numpy as np\na = np.load('" + p.string() +
                                         "')\nprint(' '.join(float(x).hex() for x in a))"));
    const NpyArray a = ReadNpy(p);
    ASSERT_EQ(a.values.size(), ref.size()) << leaf;
    for (std::size_t i = 0; i < ref.size(); ++i) ASSERT_EQ(a.values[i], ref[i]) << leaf << " element " << i;
  }
}

TEST(Npy, DtypesOrdersAndVersionsWrittenByNumpy) {
  HANDPOSE_REQUIRE_PYTHON_MODULE("numpy");
  testing::TempDir tmp;
  const std::string dir = tmp.path().string();
  Python(
      "import numpy as np\n"
      "from numpy.lib import format as F\n"
      "d = '" + dir + "/'\n"
      "np.save(d + 'f4.npy', np.array([1.5, -2.25, 3e10], dtype='<f4'))\n"
      "np.save(d + 'i8.npy', np.array([-5, 0, 2**40], dtype='<i8'))\n"
      "np.save(d + 'be.npy', np.array([0.1, 0.2], dtype='>f8'))\n"
      "np.save(d + 'u1.npy', np.array([0, 255, 7], dtype='u1'))\n"
      "np.save(d + 'b1.npy', np.array([True, False, True]))\n"
      "np.save(d + 'fortran.npy', np.asfortranarray(np.arange(6, dtype='<f8').reshape(2, 3)))\n"
      "np.save(d + 'scalar.npy', np.float64(4.5))\n"
      "with open(d + 'v2.npy', 'wb') as f: F.write_array(f, np.arange(4, dtype='<i4'), version=(2, 0))\n");
  auto a = ReadNpy(tmp / "f4.npy");
  EXPECT_EQ(a.descr, "<f4");
  EXPECT_EQ(a.values, (std::vector<double>{1.5, -2.25, static_cast<double>(3e10f)}));
  EXPECT_EQ(ReadNpy(tmp / "i8.npy").values, (std::vector<double>{-5, 0, 1099511627776.0}));
  EXPECT_EQ(ReadNpy(tmp / "be.npy").values, (std::vector<double>{0.1, 0.2}));
  EXPECT_EQ(ReadNpy(tmp / "u1.npy").values, (std::vector<double>{0, 255, 7}));
  EXPECT_EQ(ReadNpy(tmp / "b1.npy").values, (std::vector<double>{1, 0, 1}));
  a = ReadNpy(tmp / "fortran.npy");
  EXPECT_TRUE(a.fortran_order);
  EXPECT_EQ(a.shape, (std::vector<std::size_t>{2, 3}));
  EXPECT_EQ(a.values, (std::vector<double>{0, 1, 2, 3, 4, 5}));  // C order regardless of storage
  a = ReadNpy(tmp / "scalar.npy");
  EXPECT_TRUE(a.shape.empty());
  EXPECT_EQ(a.values, std::vector<double>{4.5});
  a = ReadNpy(tmp / "v2.npy");
  EXPECT_EQ(a.major_version, 2);
  EXPECT_EQ(a.values, (std::vector<double>{0, 1, 2, 3}));
  EXPECT_THROW(ReadPupilTimestamps(tmp / "fortran.npy"), InputError);  // 2-D
  EXPECT_THROW(ReadPupilTimestamps(tmp / "i8.npy"), InputError);       // not float
}

std::string Header(const std::string& dict) {
  std::string h = dict;
  while ((10 + h.size() + 1) % 64 != 0) h.push_back(' ');
  h.push_back('\n');
  std::string out = "\x93NUMPY";
  out.push_back('\x01');
  out.push_back('\x00');
  out.push_back(static_cast<char>(h.size() & 0xff));
  out.push_back(static_cast<char>(h.size() >> 8));
  return out + h;
}

void ExpectNpyError(const std::string& bytes, const std::string& needle) {
  try {
    ParseNpy(bytes, "bad.npy");
    FAIL() << "expected InputError containing '" << needle << "'";
  } catch (const InputError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("bad.npy"), std::string::npos) << what;
    EXPECT_NE(what.find(needle), std::string::npos) << what;
  }
}

TEST(Npy, MalformedFilesNameTheProblem) {
  const std::string ok_header = Header("{'descr': '<f8', 'fortran_order': False, 'shape': (2,), }");
  const std::string two(16, '\0');
  EXPECT_EQ(ParseNpy(ok_header + two, "ok.npy").values, (std::vector<double>{0, 0}));
  ExpectNpyError("PK\x03\x04 not numpy at all", "magic");
  ExpectNpyError(ok_header + two.substr(0, 12), "16 bytes");  // truncated data
  ExpectNpyError(ok_header + two + "xx", "16 bytes");          // trailing garbage
  ExpectNpyError(Header("{'descr': '<c16', 'fortran_order': False, 'shape': (2,), }") + two, "descr");
  ExpectNpyError(Header("{'descr': [('a', '<f8')], 'fortran_order': False, 'shape': (2,), }") + two, "descr");
  ExpectNpyError(Header("{'descr': '<f8', 'shape': (2,), }") + two, "fortran_order");
  ExpectNpyError(Header("{'descr': '<f8', 'fortran_order': False, 'shape': (x,), }") + two, "shape");
  std::string short_header = ok_header.substr(0, 30);
  ExpectNpyError(short_header, "header");
  ExpectNpyError(Header(""), "dict literal");  // blank header
  EXPECT_THROW(ReadNpy("/nonexistent/handpose/x.npy"), IoError);
}

}  // namespace HANDPOSE_TEST_FILE_ID
}  // namespace
}  // namespace handpose::io
