#include "handpose/core/units.hpp"

#include <cmath>

#include <gtest/gtest.h>

namespace handpose {
namespace {
namespace HANDPOSE_TEST_FILE_ID {

TEST(WrapAngle, MapsIntoHalfOpenInterval) {
  const double pi = std::numbers::pi;
  EXPECT_NEAR(WrapAngleRad(3 * pi), pi, 1e-12);
  EXPECT_NEAR(WrapAngleRad(-pi), pi, 1e-12);
  EXPECT_NEAR(WrapAngleRad(179 * kRadPerDeg + 2 * kRadPerDeg), -179 * kRadPerDeg, 1e-12);
  for (double a = -20; a < 20; a += 0.37) {
    const double w = WrapAngleRad(a);
    EXPECT_GT(w, -pi);
    EXPECT_LE(w, pi);
    EXPECT_NEAR(std::remainder(w - a, 2 * pi), 0.0, 1e-12);
  }
}

}  // namespace HANDPOSE_TEST_FILE_ID
}  // namespace
}  // namespace handpose
