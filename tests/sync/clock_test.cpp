// Contact-count signals and the offset search: the fast (segment-pair) mismatch curve
// against the direct millisecond-by-millisecond comparison, recovery of a known shift,
// and the refusals (no overlap, ambiguous minimum).
#include <gtest/gtest.h>

#include "handpose/core/error.hpp"
#include "handpose/core/rng.hpp"
#include "handpose/sync/clock.hpp"

namespace handpose::sync {
namespace {
namespace HANDPOSE_TEST_FILE_ID {

TEST(CountSignal, HoldsFromHalfAPeriodBeforeEachSample) {
  // Samples every 10 ms; the change at 30 ms starts at 25 ms.
  const CountSignal s = MakeCountSignal({0.00, 0.01, 0.02, 0.03, 0.04}, {0, 0, 0, 2, 2});
  ASSERT_EQ(s.size(), 2u);
  EXPECT_EQ(s[0].begin_ms, -5);
  EXPECT_EQ(s[0].end_ms, 25);
  EXPECT_EQ(s[0].value, 0);
  EXPECT_EQ(s[1].begin_ms, 25);
  EXPECT_EQ(s[1].end_ms, 45);
  EXPECT_EQ(s[1].value, 2);
  EXPECT_THROW(MakeCountSignal({0.0, 0.02, 0.01}, {0, 1, 0}), InputError);  // backwards
  EXPECT_THROW(MakeCountSignal({0.0, std::nan("")}, {0, 1}), InputError);
}

CountSignal RandomSignal(Rng* rng, std::int64_t start, std::int64_t end, bool unknowns) {
  CountSignal s;
  std::int64_t t = start;
  while (t < end) {
    const std::int64_t len = rng->UniformInt(1, 40);
    int v = rng->UniformInt(0, 3);
    if (unknowns && rng->Bernoulli(0.1)) v = -1;
    if (!s.empty() && s.back().value == v) s.back().end_ms += len;
    else s.push_back({t, t + len, v});
    t += len;
  }
  return s;
}

TEST(MismatchCurve, FastEqualsExhaustiveEverywhere) {
  Rng rng(7);
  for (int trial = 0; trial < 40; ++trial) {
    const CountSignal a = RandomSignal(&rng, rng.UniformInt(-50, 50), 600 + rng.UniformInt(0, 300), trial % 2 == 0);
    const CountSignal b = RandomSignal(&rng, rng.UniformInt(-50, 50), 400 + rng.UniformInt(0, 300), trial % 3 == 0);
    const std::int64_t lo = -rng.UniformInt(0, 700), hi = rng.UniformInt(0, 700);
    const MismatchCurve fast = ComputeMismatchCurve(a, b, lo, hi);
    const MismatchCurve slow = ComputeMismatchCurveBruteForce(a, b, lo, hi);
    ASSERT_EQ(fast.size(), slow.size());
    for (int i = 0; i < fast.size(); ++i) {
      ASSERT_EQ(fast.overlap_ms[static_cast<std::size_t>(i)], slow.overlap_ms[static_cast<std::size_t>(i)]) << trial << " " << i;
      ASSERT_EQ(fast.mismatch_ms[static_cast<std::size_t>(i)], slow.mismatch_ms[static_cast<std::size_t>(i)]) << trial << " " << i;
    }
  }
}

// Contacts of random length at random times, seen by a 120 Hz and a 60 Hz device.
void Sampled(Rng* rng, double offset_s, std::vector<double>* mt, std::vector<int>* mc, std::vector<double>* tt,
             std::vector<int>* tc, bool periodic = false) {
  std::vector<std::pair<double, double>> contacts;
  double t = 1.0;
  while (t < 100.0) {
    const double len = periodic ? 0.5 : rng->Uniform(0.2, 1.5);
    contacts.emplace_back(t, t + len);
    t += len + (periodic ? 0.5 : rng->Uniform(0.2, 1.5));
  }
  auto count = [&](double x) {
    int c = 0;
    for (const auto& [a, b] : contacts) c += x >= a && x < b;
    return c;
  };
  for (int i = 0; i < 120 * 100; ++i) mt->push_back(i / 120.0), mc->push_back(count(i / 120.0));
  const double phase = rng->Uniform(0, 1.0 / 60);
  for (int k = 0; k < 60 * 80; ++k) {
    const double x = 5.0 + phase + k / 60.0;  // touch clock
    tt->push_back(x);
    tc->push_back(count(offset_s + x));
  }
}

TEST(SearchOffset, RecoversKnownShiftBothSigns) {
  Rng rng(11);
  for (double offset : {-4.2374, -0.5, 0.0, 2.0011, 7.777}) {
    std::vector<double> mt, tt;
    std::vector<int> mc, tc;
    Sampled(&rng, offset, &mt, &mc, &tt, &tc);
    OffsetOptions o;
    o.max_offset_s = 10.0;
    const OffsetEstimate e = SearchOffset(MakeCountSignal(mt, mc), MakeCountSignal(tt, tc), o, "test");
    EXPECT_NEAR(e.offset_s, offset, 0.003) << offset;
    EXPECT_NEAR(e.argmin_offset_s, offset, 0.006) << offset;
    EXPECT_GT(e.margin, 0.2);
    // Near the minimum (+-300 ms) the exhaustive search sees the same curve, hence the same argmin.
    const std::int64_t c = static_cast<std::int64_t>(std::llround(e.argmin_offset_s * 1000));
    const MismatchCurve slow = ComputeMismatchCurveBruteForce(MakeCountSignal(mt, mc), MakeCountSignal(tt, tc), c - 300, c + 300);
    int best = 0;
    for (int i = 0; i < slow.size(); ++i) {
      const auto j = static_cast<std::size_t>(c - 300 + i - e.curve.first_offset_ms);
      ASSERT_EQ(slow.mismatch_ms[static_cast<std::size_t>(i)], e.curve.mismatch_ms[j]);
      ASSERT_EQ(slow.overlap_ms[static_cast<std::size_t>(i)], e.curve.overlap_ms[j]);
      if (slow.Fraction(i) < slow.Fraction(best)) best = i;
    }
    EXPECT_NEAR((c - 300 + best) / 1000.0, e.argmin_offset_s, 0.5 * e.plateau_ms / 1000.0 + 1e-9);
  }
}

TEST(SearchOffset, RefusesNoOverlapAndAmbiguity) {
  Rng rng(5);
  std::vector<double> mt, tt;
  std::vector<int> mc, tc;
  Sampled(&rng, 1.0, &mt, &mc, &tt, &tc);
  OffsetOptions o;
  o.max_offset_s = 10.0;
  o.center_s = 300.0;  // every candidate offset puts the touch log far past the mocap
  try {
    SearchOffset(MakeCountSignal(mt, mc), MakeCountSignal(tt, tc), o, "ctx");
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("do not overlap"), std::string::npos) << e.what();
  }
  std::vector<double> pt, pq;
  std::vector<int> pc, qc;
  Sampled(&rng, 1.0, &pt, &pc, &pq, &qc, /*periodic=*/true);
  OffsetOptions p;
  p.max_offset_s = 5.0;
  try {
    SearchOffset(MakeCountSignal(pt, pc), MakeCountSignal(pq, qc), p, "ctx");
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("ambiguous"), std::string::npos) << e.what();
    // The refusal says what would decide it.
    EXPECT_NE(std::string(e.what()).find("a longer overlap"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("max_offset_s"), std::string::npos) << e.what();
  }
}

TEST(FitClock, RecoversDriftOnALongSignal) {
  // 30 min of contacts, 50 ppm: 90 ms over the session.
  Rng rng(3);
  std::vector<std::pair<double, double>> contacts;
  for (double t = 1.0; t < 1800.0;) {
    const double len = rng.Uniform(0.2, 1.5);
    contacts.emplace_back(t, t + len);
    t += len + rng.Uniform(0.2, 1.5);
  }
  auto count = [&](double x) {
    auto it = std::upper_bound(contacts.begin(), contacts.end(), std::make_pair(x, 1e300));
    return it != contacts.begin() && x < std::prev(it)->second ? 1 : 0;
  };
  const double offset = -3.21, drift = 50e-6;
  std::vector<double> mt, tt;
  std::vector<int> mc, tc;
  for (int i = 0; i < 120 * 1800; ++i) mt.push_back(i / 120.0), mc.push_back(count(i / 120.0));
  for (int k = 0; k < 60 * 1790; ++k) {
    const double x = 5.0 + k / 60.0;
    tt.push_back(x);
    tc.push_back(count(offset + (1 + drift) * x));
  }
  OffsetOptions o;
  o.max_offset_s = 10.0;
  DriftOptions d;
  d.window_s = 60.0;
  const ClockFit fit = FitClock(mt, mc, tt, tc, o, true, d, "test");
  EXPECT_NEAR(fit.drift_ppm, 50.0, 3.0);
  EXPECT_NEAR(fit.offset_s, offset, 0.002);
  EXPECT_GT(fit.windows_used, 20);
}

}  // namespace HANDPOSE_TEST_FILE_ID
}  // namespace
}  // namespace handpose::sync
