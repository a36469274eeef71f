#include "handpose/report/stats.hpp"

#include <cmath>
#include <sstream>
#include <vector>

#include <gtest/gtest.h>

#include "handpose/core/rng.hpp"
#include "handpose/core/error.hpp"
#include "testing/testing.hpp"

namespace handpose::report {
namespace {
namespace HANDPOSE_TEST_FILE_ID {

TEST(Stats, MeanSemMedianByHand) {
  const std::vector<double> x{2, 4, 4, 4, 5, 5, 7, 9};
  EXPECT_DOUBLE_EQ(Mean(x), 5.0);
  EXPECT_NEAR(SampleStdDev(x), std::sqrt(32.0 / 7.0), 1e-12);
  EXPECT_NEAR(StandardErrorOfMean(x), std::sqrt(32.0 / 7.0) / std::sqrt(8.0), 1e-12);
  EXPECT_DOUBLE_EQ(Median(x), 4.5);
  const std::vector<double> odd{3, 1, 2};
  EXPECT_DOUBLE_EQ(Median(odd), 2.0);
}

TEST(Stats, IncompleteBetaClosedForms) {
  // I_x(1, 1) = x;  I_x(a, 1) = x^a;  t with 1 dof is Cauchy: p = 1 - 2 atan(|t|)/pi.
  for (double x : {0.1, 0.5, 0.9}) {
    EXPECT_NEAR(RegularizedIncompleteBeta(1, 1, x), x, 1e-12);
    EXPECT_NEAR(RegularizedIncompleteBeta(3.5, 1, x), std::pow(x, 3.5), 1e-12);
  }
  for (double t : {0.3, 1.0, 4.0}) EXPECT_NEAR(StudentTTwoSidedP(t, 1), 1 - 2 * std::atan(t) / M_PI, 1e-10);
  // 2 dof: p = 1 - |t| / sqrt(2 + t^2).
  for (double t : {0.5, 2.0, 10.0}) EXPECT_NEAR(StudentTTwoSidedP(t, 2), 1 - t / std::sqrt(2 + t * t), 1e-10);
}

TEST(Stats, PairedTTestMatchesScipy) {
  HANDPOSE_REQUIRE_PYTHON_MODULE("scipy");
  Rng rng(3);
  std::vector<double> a, b;
  for (int i = 0; i < 40; ++i) {
    const double base = rng.Normal(0.6, 0.2);
    a.push_back(base + rng.Normal(0.03, 0.05));
    b.push_back(base);
  }
  const TTestResult r = PairedTTest(a, b);
  std::ostringstream code;
  code.precision(17);
  code << "from scipy import stats\na=[";
  for (double v : a) code << v << ",";
  code << "]\nb=[";
  for (double v : b) code << v << ",";
  code << "]\nr=stats.ttest_rel(a,b)\nprint('%.17g %.17g' % (r.statistic, r.pvalue))\n";
  const auto out = testing::RunProcess({testing::DebianPython(), "-c", code.str()});
  ASSERT_EQ(out.exit_code, 0) << out.err;
  std::istringstream in(out.out);
  double t_ref = 0, p_ref = 0;
  in >> t_ref >> p_ref;
  EXPECT_NEAR(r.t, t_ref, 1e-9 * std::abs(t_ref));
  EXPECT_NEAR(r.p_two_sided, p_ref, 1e-9 + 1e-7 * p_ref);
  EXPECT_EQ(r.dof, 39);
}

TEST(Stats, PairedTTestRejectsMismatchedSizes) {
  const std::vector<double> a{1, 2, 3}, b{1, 2};
  EXPECT_THROW(PairedTTest(a, b), handpose::Error);
}

}  // namespace HANDPOSE_TEST_FILE_ID
}  // namespace
}  // namespace handpose::report
