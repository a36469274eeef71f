#include "handpose/core/sha256.hpp"

#include <gtest/gtest.h>

#include "handpose/core/error.hpp"

#include "testing/testing.hpp"

namespace handpose {
namespace {
namespace HANDPOSE_TEST_FILE_ID {

// FIPS 180-4 / NIST example vectors.
TEST(Sha256, KnownVectors) {
  EXPECT_EQ(Sha256Hex(""), "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
  EXPECT_EQ(Sha256Hex("abc"), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
  EXPECT_EQ(Sha256Hex("abcdbcdecdefdefgefghfghighijhijkijkljklmklmnlmnomnopnopq"),
            "248d6a61d20638b8e5c026930c3e6039a33ce45964ff2167f6ecedd419db06c1");
  EXPECT_EQ(Sha256Hex(std::string(1000000, 'a')),
            "cdc76e5c9914fb9281a1c7e284d73e67f1809a48a497200e046d39ccc7112cd0");
}

TEST(Sha256, ChunkingDoesNotMatter) {
  std::string data;
  for (int i = 0; i < 1000; ++i) data += static_cast<char>(i * 7 + 3);
  const std::string whole = Sha256Hex(data);
  for (std::size_t step : {1u, 3u, 63u, 64u, 65u, 999u}) {
    Sha256 h;
    for (std::size_t i = 0; i < data.size(); i += step) h.Update(std::string_view(data).substr(i, step));
    EXPECT_EQ(h.HexDigest(), whole) << "step " << step;
  }
}

TEST(Sha256, FileMatchesSha256sum) {
  testing::TempDir tmp;
  std::string data;
  for (int i = 0; i < 200000; ++i) data += static_cast<char>((i * 31) ^ (i >> 3));
  testing::WriteText(tmp / "blob", data);
  auto r = testing::RunProcess({"/usr/bin/sha256sum", (tmp / "blob").string()});
  ASSERT_EQ(r.exit_code, 0);
  EXPECT_EQ(Sha256File(tmp / "blob"), r.out.substr(0, 64));
  EXPECT_THROW(Sha256File(tmp / "missing"), IoError);
}

}  // namespace HANDPOSE_TEST_FILE_ID
}  // namespace
}  // namespace handpose
