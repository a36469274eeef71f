// The trajectory clock fit (trajectory.hpp) on synthetic paths with a known clock and map:
// interpolation exact where the closed form says it must be, recovery of offset, drift
// and the 2-D map, and standard errors checked against the spread over noise draws.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include <Eigen/Geometry>

#include "handpose/sync/trajectory.hpp"

namespace handpose::sync {
namespace {
namespace HANDPOSE_TEST_FILE_ID {

// A quadratic path u(t) = a + b t + c t^2 per axis: Catmull-Rom reproduces quadratics, and
// a least-squares slope of symmetric frames is the derivative at their centre.
TEST(Trajectory, InterpolationAndVelocityAreExactOnQuadratics) {
  FingertipPaths p;
  p.rate_hz = 120.0;
  p.uv_cm.resize(200, 10);
  auto u = [](double t) { return Eigen::Vector2d(1.0 + 2.0 * t + 0.7 * t * t, -3.0 + 0.5 * t - 1.1 * t * t); };
  auto du = [](double t) { return Eigen::Vector2d(2.0 + 1.4 * t, 0.5 - 2.2 * t); };
  for (int i = 0; i < 200; ++i)
    for (int f = 0; f < 5; ++f) p.uv_cm.row(i).segment<2>(2 * f) = u(i / 120.0).transpose();
  for (double t : {0.31, 0.5012, 1.2}) {
    Eigen::Vector2d pos, vel;
    ASSERT_TRUE(InterpolatePath(p, 2, t, &pos, &vel));
    EXPECT_LT((pos - u(t)).norm(), 1e-12);
    EXPECT_LT((vel - du(t)).norm(), 1e-10);
    ASSERT_TRUE(PathChordVelocity(p, 2, t, 8, &vel));
    const double mid = (std::floor(t * 120.0) + 0.5) / 120.0;  // the interval's middle
    EXPECT_LT((vel - du(mid)).norm(), 1e-9);
  }
  // Unknown frames: the bracketing ones make the sample unusable; a gap beside the
  // interval does not.
  p.uv_cm.row(60).setConstant(std::nan(""));
  Eigen::Vector2d pos, vel;
  EXPECT_FALSE(InterpolatePath(p, 0, 60.5 / 120.0, &pos, &vel));
  EXPECT_FALSE(InterpolatePath(p, 0, 59.5 / 120.0, &pos, &vel));
  EXPECT_TRUE(InterpolatePath(p, 0, 61.5 / 120.0, &pos, &vel));
  EXPECT_FALSE(InterpolatePath(p, 0, -0.01, &pos, &vel));
}

struct Scene {
  FingertipPaths paths;
  std::vector<TrajectorySample> samples;
};

// Three fingers scrubbing (sinusoids of 0.6-1.3 Hz, 1-3 cm) for 60 s; mocap 120 Hz with
// white noise, touches at ~60 Hz (jittered) on a clock with the given offset/drift, in a
// frame rotated and shifted against the plane, each finger with its own pad offset.
Scene MakeScene(double offset_s, double drift_ppm, double angle, const Eigen::Vector2d& shift, double touch_noise_cm,
                double mocap_noise_cm, unsigned seed) {
  std::mt19937 gen(seed);
  std::normal_distribution<double> n01(0.0, 1.0);
  std::uniform_real_distribution<double> jitter(-0.001, 0.001);
  Scene s;
  const int frames = 120 * 70;
  s.paths.rate_hz = 120.0;
  s.paths.uv_cm.resize(frames, 10);
  s.paths.uv_cm.setConstant(std::nan(""));
  auto path = [](int f, double t) {
    const double w = 2 * M_PI * (0.6 + 0.35 * f), a = 1.0 + 0.7 * f;
    return Eigen::Vector2d(5.0 + 3 * f + a * std::sin(w * t), 8.0 + a * 0.6 * std::cos(0.7 * w * t + f));
  };
  for (int i = 0; i < frames; ++i)
    for (int f = 0; f < 3; ++f)
      s.paths.uv_cm.row(i).segment<2>(2 * f) =
          (path(f, i / 120.0) + mocap_noise_cm * Eigen::Vector2d(n01(gen), n01(gen))).transpose();
  const Eigen::Matrix2d r = Eigen::Rotation2Dd(angle).toRotationMatrix();
  const Eigen::Vector2d pad[3] = {{0.1, -0.05}, {-0.08, 0.02}, {0.0, 0.12}};
  for (int k = 0; k < 60 * 60; ++k) {
    const double tt = 1.0 + k / 60.0 + jitter(gen);
    const double tm = offset_s + (1 + drift_ppm * 1e-6) * tt;
    for (int f = 0; f < 3; ++f) {
      TrajectorySample smp;
      smp.touch_time_s = tt;
      smp.finger = f;
      // plane = R xy + shift + pad  =>  xy = R^T (plane - shift - pad)
      smp.xy_cm = r.transpose() * (path(f, tm) - shift - pad[f]) + touch_noise_cm * Eigen::Vector2d(n01(gen), n01(gen));
      s.samples.push_back(smp);
    }
  }
  return s;
}

TEST(Trajectory, RecoversClockAndMapWithoutNoiseExactly) {
  const Eigen::Vector2d shift(0.4, -0.3);
  const Scene s = MakeScene(-4.21, 35.0, 0.03, shift, 0.0, 0.0, 1);
  TrajectoryFitOptions o;
  o.drift_prior_ppm = 0;  // no shrinkage: the noise-free answer is the truth
  // Start 12 ms and 30 ppm off, map at identity.
  const TrajectoryFit fit = FitClockToTrajectories(s.paths, s.samples, -4.21 + 0.012, 5.0, 0.0, Eigen::Vector2d::Zero(), o);
  ASSERT_TRUE(fit.ok) << fit.reason;
  EXPECT_NEAR(fit.offset_s, -4.21, 2e-6);
  EXPECT_NEAR(fit.drift_ppm, 35.0, 0.1);
  EXPECT_NEAR(fit.rotation_rad, 0.03, 1e-6);
  EXPECT_GT(fit.moving_samples, 3000);
}

// 20 noise draws (touch 1 mm, mocap 0.4 mm, both white): the offset is unbiased, its
// reported standard error matches the spread across draws.
TEST(Trajectory, StandardErrorsMatchTheSpreadOverNoiseDraws) {
  const double truth = 2.345;
  std::vector<double> err, se;
  for (unsigned seed = 0; seed < 20; ++seed) {
    const Scene s = MakeScene(truth, -20.0, -0.02, Eigen::Vector2d(-0.2, 0.5), 0.1, 0.04, 100 + seed);
    const TrajectoryFit fit = FitClockToTrajectories(s.paths, s.samples, truth - 0.004, 0.0, 0.0, Eigen::Vector2d::Zero(),
                                                     TrajectoryFitOptions{});
    ASSERT_TRUE(fit.ok) << fit.reason;
    err.push_back((fit.offset_s - truth) * 1e3);
    se.push_back(fit.offset_se_s * 1e3);
  }
  double mean = 0, var = 0, mean_se = 0;
  for (double e : err) mean += e / err.size();
  for (double e : err) var += (e - mean) * (e - mean) / (err.size() - 1);
  for (double v : se) mean_se += v / se.size();
  const double sd = std::sqrt(var);
  std::printf("offset error over 20 draws: mean %+.4f ms, sd %.4f ms; mean reported se %.4f ms\n", mean, sd, mean_se);
  EXPECT_LT(std::abs(mean), 3.0 * sd / std::sqrt(20.0) + 0.01);  // unbiased
  EXPECT_GT(mean_se / sd, 0.6);
  EXPECT_LT(mean_se / sd, 1.7);
}

TEST(Trajectory, RefusesWithoutMotionAndKeepsTheStart) {
  Scene s = MakeScene(1.0, 0.0, 0.0, Eigen::Vector2d::Zero(), 0.1, 0.04, 5);
  // Freeze every path: no timing information.
  for (Eigen::Index i = 1; i < s.paths.uv_cm.rows(); ++i) s.paths.uv_cm.row(i) = s.paths.uv_cm.row(0);
  const TrajectoryFit fit = FitClockToTrajectories(s.paths, s.samples, 1.0, 0.0, 0.0, Eigen::Vector2d::Zero(), {});
  EXPECT_FALSE(fit.ok);
  EXPECT_NE(fit.reason.find("moving"), std::string::npos) << fit.reason;
  EXPECT_EQ(fit.offset_s, 1.0);
  EXPECT_FALSE(FitClockToTrajectories(s.paths, {}, 1.0, 0.0, 0.0, Eigen::Vector2d::Zero(), {}).ok);
}

}  // namespace HANDPOSE_TEST_FILE_ID
}  // namespace
}  // namespace handpose::sync
