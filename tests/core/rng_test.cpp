#include "handpose/core/rng.hpp"

#include <cmath>
#include <vector>

#include <gtest/gtest.h>

namespace handpose {
namespace {
namespace HANDPOSE_TEST_FILE_ID {

TEST(Rng, SameSeedSameStream) {
  Rng a(42), b(42), c(43);
  bool differs = false;
  for (int i = 0; i < 100; ++i) {
    const double x = a.Normal(), y = b.Normal(), z = c.Normal();
    EXPECT_EQ(x, y);
    differs |= (x != z);
  }
  EXPECT_TRUE(differs);
}

TEST(Rng, NormalMoments) {
  Rng r(7);
  const int n = 200000;
  double sum = 0, sum2 = 0, sum4 = 0;
  for (int i = 0; i < n; ++i) {
    const double x = r.Normal(2.0, 3.0);
    sum += x;
    sum2 += (x - 2.0) * (x - 2.0);
    sum4 += std::pow((x - 2.0) / 3.0, 4);
  }
  EXPECT_NEAR(sum / n, 2.0, 0.03);               // 5 sigma of the mean is 3*5/sqrt(n) ~ 0.034
  EXPECT_NEAR(std::sqrt(sum2 / n), 3.0, 0.03);
  EXPECT_NEAR(sum4 / n, 3.0, 0.08);              // Gaussian kurtosis
}

TEST(Rng, UniformIntCoversInclusiveRange) {
  Rng r(1);
  std::vector<int> counts(5, 0);
  for (int i = 0; i < 50000; ++i) {
    const int k = r.UniformInt(-2, 2);
    ASSERT_GE(k, -2);
    ASSERT_LE(k, 2);
    counts[static_cast<std::size_t>(k + 2)]++;
  }
  for (int c : counts) EXPECT_NEAR(c, 10000, 500);
}

TEST(Rng, DerivedStreamsDiffer) {
  Rng a = Rng::Derive(5, 0), b = Rng::Derive(5, 1), a2 = Rng::Derive(5, 0);
  EXPECT_NE(a.NextU64(), b.NextU64());
  Rng a3 = Rng::Derive(5, 0);
  EXPECT_EQ(a2.NextU64(), a3.NextU64());
}

}  // namespace HANDPOSE_TEST_FILE_ID
}  // namespace
}  // namespace handpose
