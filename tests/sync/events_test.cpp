// Contact transitions and the event clock fit: crossing times of piecewise-linear heights
// against the closed form, touch begins/ends of hand-built frames, and the fit's recovery
// of a known offset and drift (exact without noise; within its standard errors with).
#include <gtest/gtest.h>

#include <cmath>

#include "handpose/core/rng.hpp"
#include "handpose/sync/events.hpp"

namespace handpose::sync {
namespace {
namespace HANDPOSE_TEST_FILE_ID {

TEST(MocapContactEvents, InterpolatedCrossingsAndHysteresis) {
  // 100 Hz, linear ramps: 2.0 cm at t = 0 down to 0 at t = 0.2 s, rest,
  // back up from t=0.6 to 2.0 at t=0.8. Threshold 0.5 cm: crossings at 0.15 and 0.65 s.
  std::vector<double> t;
  Eigen::MatrixXd h(101, 1);
  for (int i = 0; i <= 100; ++i) {
    const double x = i / 100.0;
    t.push_back(x);
    h(i, 0) = x < 0.2 ? 2.0 - 10.0 * x : (x < 0.6 ? 0.0 : std::min(2.0, 10.0 * (x - 0.6)));
  }
  h(50, 0) = 0.55;  // noise just above the threshold inside the contact: within the hysteresis
  const auto e = MocapContactEvents(t, h, 0.5, 0.1, 0.03);
  ASSERT_EQ(e.size(), 2u);
  EXPECT_TRUE(e[0].begin);
  EXPECT_NEAR(e[0].time_s, 0.15, 1e-12);
  EXPECT_FALSE(e[1].begin);
  EXPECT_NEAR(e[1].time_s, 0.65, 1e-12);
  // An unknown frame next to the touch-down: that begin is not timed, the end still is.
  h(15, 0) = std::nan("");
  const auto g = MocapContactEvents(t, h, 0.5, 0.1, 0.03);
  ASSERT_EQ(g.size(), 1u);
  EXPECT_FALSE(g[0].begin);
}

TEST(TouchContactEvents, MiddlesOfTheBracketingFrames) {
  // Frames every 10 ms; contact 7 lives in frames 2..4, contact 8 from frame 3 to the end.
  const std::vector<double> t = {0.00, 0.01, 0.02, 0.03, 0.04, 0.05, 0.06};
  const std::vector<std::vector<int>> ids = {{}, {}, {7}, {7, 8}, {7, 8}, {8}, {8}};
  const auto e = TouchContactEvents(t, ids);
  ASSERT_EQ(e.size(), 3u);  // 7 begin, 8 begin, 7 end (8 never ends inside the log)
  EXPECT_NEAR(e[0].time_s, 0.015, 1e-12);
  EXPECT_NEAR(e[0].half_width_s, 0.005, 1e-12);
  EXPECT_TRUE(e[0].begin);
  EXPECT_NEAR(e[1].time_s, 0.025, 1e-12);
  EXPECT_EQ(e[1].source, 8);
  EXPECT_NEAR(e[2].time_s, 0.045, 1e-12);
  EXPECT_FALSE(e[2].begin);
  // A log without empty frames (events only): the neighbour 1 s away bounds nothing,
  // one period does.
  const auto f = TouchContactEvents({0.0, 0.01, 0.02, 1.02, 1.03}, {{1}, {1}, {1}, {2}, {2}});
  ASSERT_EQ(f.size(), 2u);
  EXPECT_NEAR(f[0].time_s, 0.025, 1e-12);  // end of 1 in [0.02, 0.03)
  EXPECT_NEAR(f[1].time_s, 1.015, 1e-12);  // begin of 2 in (1.01, 1.02]
}

// Transitions at random times; mocap sees them at offset + (1 + d) t plus a bias that is
// early at touch-down and late at lift-off, touch at the middle of its 60 Hz frame.
void Simulate(Rng* rng, double offset, double ppm, double noise_s, std::vector<ContactEvent>* mocap,
              std::vector<ContactEvent>* touch) {
  for (double t = 1.0; t < 300.0; t += rng->Uniform(0.5, 1.5)) {
    for (int kind = 0; kind < 2; ++kind) {
      const double tt = t + kind * 0.4;
      const double m = offset + (1 + ppm * 1e-6) * tt + (kind == 0 ? -0.02 : 0.02) + (noise_s > 0 ? rng->Normal(0, noise_s) : 0);
      mocap->push_back({m, 0.0, kind == 0, 0});
      // Frame grid with a random phase: the change lies in (k - 1, k] / 60 s.
      const double frame = std::ceil(tt * 60.0) / 60.0;
      touch->push_back({noise_s > 0 ? frame - 1.0 / 120 : tt, 1.0 / 120, kind == 0, static_cast<int>(t * 10)});
    }
  }
  auto by_time = [](const ContactEvent& a, const ContactEvent& b) { return a.time_s < b.time_s; };
  std::sort(mocap->begin(), mocap->end(), by_time);
  std::sort(touch->begin(), touch->end(), by_time);
}

TEST(FitClockToEvents, ExactWithoutNoiseBothSigns) {
  for (double offset : {-7.3, 4.25}) {
    for (double ppm : {-60.0, 45.0}) {
      Rng rng(3);
      std::vector<ContactEvent> m, t;
      Simulate(&rng, offset, ppm, 0.0, &m, &t);
      EventFitOptions o;
      o.drift_prior_ppm = 0.0;  // no shrinkage: the exact line
      // Coarse clock 30 ms off and no drift, as the count search would leave it.
      const EventClockFit f = FitClockToEvents(m, t, offset + 0.03, 0.0, o, "test");
      ASSERT_TRUE(f.ok);
      EXPECT_NEAR(f.offset_s, offset, 1e-7);
      EXPECT_NEAR(f.drift_ppm, ppm, 1e-3);
      EXPECT_NEAR(f.begin_intercept_s - offset, -0.02, 1e-7);
      EXPECT_NEAR(f.end_intercept_s - offset, 0.02, 1e-7);
      EXPECT_TRUE(f.drift_fitted);
    }
  }
}

TEST(FitClockToEvents, NoisyWithinStandardErrorsAndRefusesTooFew) {
  Rng rng(9);
  std::vector<ContactEvent> m, t;
  Simulate(&rng, -2.5, 30.0, 0.006, &m, &t);
  // Outliers: spurious mocap transitions that the touch log does not have.
  for (int k = 0; k < 20; ++k) m.push_back({rng.Uniform(0, 300), 0.0, k % 2 == 0, 1});
  std::sort(m.begin(), m.end(), [](const ContactEvent& a, const ContactEvent& b) { return a.time_s < b.time_s; });
  EventFitOptions o;
  const EventClockFit f = FitClockToEvents(m, t, -2.5 + 0.02, 0.0, o, "test");
  ASSERT_TRUE(f.ok);
  std::printf("offset err %.3f ms (se %.3f), drift %.2f +- %.2f ppm, sigma %.2f ms, %d+%d matched\n",
              (f.offset_s + 2.5) * 1e3, f.offset_se_s * 1e3, f.drift_ppm, f.drift_se_ppm, f.robust_sigma_ms,
              f.matched_begins, f.matched_ends);
  EXPECT_LT(std::abs(f.offset_s + 2.5), 4 * f.offset_se_s);
  EXPECT_LT(std::abs(f.drift_ppm - 30.0), 4 * f.drift_se_ppm);
  // Independent reference for the noise: 6 ms mocap plus a uniform 1/60 s touch frame.
  EXPECT_NEAR(f.robust_sigma_ms, std::sqrt(36.0 + 1e6 / 3600.0 / 12.0), 1.5);
  // Three transitions are no basis for a clock.
  std::vector<ContactEvent> few(t.begin(), t.begin() + 3);
  const EventClockFit g = FitClockToEvents(m, few, -2.48, 0.0, o, "test");
  EXPECT_FALSE(g.ok);
  EXPECT_DOUBLE_EQ(g.offset_s, -2.48);
}

}  // namespace HANDPOSE_TEST_FILE_ID
}  // namespace
}  // namespace handpose::sync
