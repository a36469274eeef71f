// Unit constants. Names carry units as suffixes (_mm, _cm, _in, _deg, _rad, _s,
// _hz), see docs/conventions.md.
#pragma once

#include <limits>
#include <numbers>

namespace handpose {

inline constexpr double kMmPerInch = 25.4;
inline constexpr double kCmPerInch = 2.54;
inline constexpr double kMmPerCm = 10.0;
inline constexpr double kRadPerDeg = std::numbers::pi / 180.0;
inline constexpr double kDegPerRad = 180.0 / std::numbers::pi;
// "No value" in double arrays of readings (a marker not seen, a channel missing).
inline constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// Wraps an angle to (-pi, pi].
double WrapAngleRad(double angle_rad);

}  // namespace handpose
