// Metric definitions (thesis §6.6, §8.2) against cases worked out by hand, and the paired
// t-test on the likelihood of the true class against scipy.stats.ttest_rel.
#include <cmath>
#include <fstream>

#include <fmt/format.h>
#include <gtest/gtest.h>

#include "handpose/core/rng.hpp"
#include "handpose/core/error.hpp"
#include "handpose/eval/metrics.hpp"
#include "testing/testing.hpp"

namespace handpose::eval {
namespace {
namespace HANDPOSE_TEST_FILE_ID {

// Trial A (subject s1, 10 fps): labels 0 0 1 1 1 1 0 2 2 0, touching points at frames 4 and 8.
// Trial B (subject s2): labels 0 1 1 0, touching point at frame 2.
// Predictions: A 0 1 1 0 1 1 0 2 1 0, B 0 1 1 0.
struct Case {
  io::GraspSamples s;
  Eigen::MatrixXf l;
};

Case HandCase() {
  Case c;
  io::GraspSamples& s = c.s;
  s.class_names = {"idle", "g1", "g2"};
  s.trial_names = {"A", "B"};
  s.subject_names = {"s1", "s2"};
  s.object_names = {"o"};
  const std::vector<int> labels = {0, 0, 1, 1, 1, 1, 0, 2, 2, 0, 0, 1, 1, 0};
  const std::vector<int> pred = {0, 1, 1, 0, 1, 1, 0, 2, 1, 0, 0, 1, 1, 0};
  const std::vector<int> touch = {-1, -1, 4, 4, 4, 4, -1, 8, 8, -1, -1, 2, 2, -1};
  c.l.resize(14, 3);
  for (int i = 0; i < 14; ++i) {
    const bool b = i >= 10;
    s.label.push_back(labels[static_cast<std::size_t>(i)]);
    s.trial.push_back(b);
    s.subject.push_back(b);
    s.object.push_back(0);
    s.frame_index.push_back(b ? i - 10 : i);
    s.touch_frame.push_back(touch[static_cast<std::size_t>(i)]);
    s.time_s.push_back(0.1 * (b ? i - 10 : i));
    c.l.row(i).setConstant(0.1f);
    c.l(i, pred[static_cast<std::size_t>(i)]) = 0.8f;
  }
  io::ValidateGraspSamples(s);
  return c;
}

TEST(Metrics, ErrorAndGraspError) {
  const Case c = HandCase();
  const auto pred = Argmax(c.l);
  const std::span<const std::int32_t> labels(c.s.label.data(), 10), p(pred.data(), 10);
  const ErrorRates e = ComputeErrors(labels, p);  // trial A only
  EXPECT_EQ(e.frames, 10);
  EXPECT_EQ(e.grasp_frames, 6);
  EXPECT_DOUBLE_EQ(e.error, 3.0 / 10);
  EXPECT_DOUBLE_EQ(e.grasp_error, 2.0 / 6);
  const ErrorRates none = ComputeErrors(std::span<const std::int32_t>(c.s.label.data(), 2), std::span<const std::int32_t>(pred.data(), 2));
  EXPECT_TRUE(std::isnan(none.grasp_error));
  EXPECT_DOUBLE_EQ(none.error, 0.5);
  EXPECT_NEAR(ChanceError(6), 0.8333, 1e-4);  // thesis §6.6: 0.83
  EXPECT_DOUBLE_EQ(ChanceError(5), 0.8);      // thesis §6.8.2
}

TEST(Metrics, ArgmaxTakesTheFirstMaximum) {
  Eigen::MatrixXf l(2, 3);
  l << 0.2f, 0.4f, 0.4f, 0.5f, 0.1f, 0.4f;
  EXPECT_EQ(Argmax(l), (std::vector<std::int32_t>{1, 0}));
}

TEST(Metrics, Confusion) {
  const Case c = HandCase();
  const auto pred = Argmax(c.l);
  const Eigen::MatrixXd m = ConfusionCounts(std::span<const std::int32_t>(c.s.label.data(), 10), std::span<const std::int32_t>(pred.data(), 10), 3);
  Eigen::MatrixXd want(3, 3);
  want << 3, 1, 0, 1, 3, 0, 0, 1, 1;
  EXPECT_EQ(m, want);
  const Eigen::MatrixXd n = NormalizeRows(m);
  EXPECT_DOUBLE_EQ(n(0, 0), 0.75);
  EXPECT_DOUBLE_EQ(n(2, 1), 0.5);
  Eigen::MatrixXd empty_row = m;
  empty_row.row(2).setZero();
  EXPECT_TRUE(std::isnan(NormalizeRows(empty_row)(2, 0)));
}

TEST(Metrics, GraspConfusionIgnoresIdleFramesAndIdleLikelihood) {
  // Four classes (idle, g1, g2, g3). Rows: true label; the idle column is the largest in
  // frames 1 and 3, so ConfusionCounts would put them under idle; among the grasps the
  // most likely one is counted instead. Frame 0 is idle and is not counted.
  const std::vector<std::int32_t> labels = {0, 1, 1, 2, 3, 3};
  Eigen::MatrixXf l(6, 4);
  l << 0.7, 0.1, 0.1, 0.1,  //
      0.6, 0.1, 0.3, 0.0,   // g1 -> g2 (idle ignored)
      0.2, 0.5, 0.2, 0.1,   // g1 -> g1
      0.5, 0.2, 0.2, 0.1,   // g2 -> g1 (tie of g1 and g2: the first)
      0.1, 0.1, 0.1, 0.7,   // g3 -> g3
      0.3, 0.0, 0.4, 0.3;   // g3 -> g2
  Eigen::MatrixXd want(3, 3);
  want << 1, 1, 0,  //
      1, 0, 0,      //
      0, 1, 1;
  EXPECT_EQ(GraspConfusionCounts(labels, l), want);
  EXPECT_THROW(GraspConfusionCounts(std::vector<std::int32_t>{0, 1}, l), Error);
  EXPECT_THROW(GraspConfusionCounts(std::vector<std::int32_t>{0, 1, 1, 2, 3, 4}, l), Error);
}

TEST(Metrics, GraspInstancesAndTouchRows) {
  const Case c = HandCase();
  const auto g = GraspInstances(c.s);
  ASSERT_EQ(g.size(), 3u);
  EXPECT_EQ(g[0].begin, 2);
  EXPECT_EQ(g[0].end, 6);
  EXPECT_EQ(g[0].touch_row, 4);
  EXPECT_EQ(g[1].label, 2);
  EXPECT_EQ(g[1].touch_row, 8);
  EXPECT_EQ(g[2].begin, 11);
  EXPECT_EQ(g[2].touch_row, 12);  // frame 2 of trial B
  EXPECT_EQ(g[2].subject, 1);
}

TEST(Metrics, AccuracyBeforeTouch) {
  Case c = HandCase();
  // Only trial A: instance 1 touches at row 4 (rows 2..5), instance 2 at row 8 (rows 7..8).
  c.s = io::SelectTrials(c.s, {true, false});
  c.l.conservativeResize(10, 3);
  const AccuracyCurve a = AccuracyBeforeTouch(c.s, c.l, 0.2);
  ASSERT_EQ(a.x.size(), 3u);
  EXPECT_NEAR(a.x[0], -0.2, 1e-9);
  EXPECT_NEAR(a.x[2], 0.0, 1e-12);
  // d = 0: rows 4 (ok), 8 (wrong); d = 1: rows 3 (wrong), 7 (ok); d = 2: row 2 (ok), row 6 is not in grasp 2.
  EXPECT_EQ(a.count, (std::vector<std::int64_t>{1, 2, 2}));
  EXPECT_DOUBLE_EQ(a.accuracy[0], 1.0);
  EXPECT_DOUBLE_EQ(a.accuracy[1], 0.5);
  EXPECT_DOUBLE_EQ(a.accuracy[2], 0.5);
  EXPECT_NEAR(TimeAccuracyStaysAbove(a, 0.5), 0.2, 1e-9);
  EXPECT_TRUE(std::isnan(TimeAccuracyStaysAbove(a, 0.7)));
}

TEST(Metrics, ThresholdCrossingTime) {
  AccuracyCurve c;
  c.x = {-0.3, -0.2, -0.1, 0.0};
  c.accuracy = {0.9, 0.6, 0.8, 0.95};
  EXPECT_NEAR(TimeAccuracyStaysAbove(c, 0.7), 0.1, 1e-12);  // the dip at -0.2 s ends the run
  EXPECT_NEAR(TimeAccuracyStaysAbove(c, 0.5), 0.3, 1e-12);
  EXPECT_NEAR(TimeAccuracyStaysAbove(c, 0.95), 0.0, 1e-12);
  EXPECT_TRUE(std::isnan(TimeAccuracyStaysAbove(c, 0.96)));
}

TEST(Metrics, NormalisedTime) {
  Case c = HandCase();
  const AccuracyCurve a = AccuracyOverNormalisedTime(c.s, c.l, 4);
  // Steps map to rows begin + floor((s + 0.5) len / 4): grasp A1 (len 4) rows 2,3,4,5 -> ok, no, ok, ok;
  // A2 (len 2) rows 7,7,8,8 -> ok, ok, no, no; B1 (len 2) rows 11,11,12,12 -> all ok.
  EXPECT_EQ(a.count, (std::vector<std::int64_t>{3, 3, 3, 3}));
  EXPECT_DOUBLE_EQ(a.accuracy[0], 1.0);
  EXPECT_DOUBLE_EQ(a.accuracy[1], 2.0 / 3);
  EXPECT_DOUBLE_EQ(a.accuracy[2], 2.0 / 3);
  EXPECT_DOUBLE_EQ(a.accuracy[3], 2.0 / 3);
  std::int64_t used = 0;
  const Eigen::MatrixXd area = LikelihoodOverNormalisedTime(c.s, c.l, 1, 4, false, &used);
  EXPECT_EQ(used, 2);  // A1 and B1
  EXPECT_NEAR(area(0, 1), 0.8, 1e-6);  // rows 2 and 11 both predict g1
  EXPECT_NEAR(area(1, 0), 0.45, 1e-6);  // row 3 predicts idle, row 11 g1
  EXPECT_NEAR(area(1, 1), 0.45, 1e-6);
  EXPECT_NEAR(area.row(2).sum(), 1.0, 1e-6);
  // To the touching point: A1 spans rows 2..4, B1 rows 11..12.
  const Eigen::MatrixXd to_touch = LikelihoodOverNormalisedTime(c.s, c.l, 1, 3, true, &used);
  EXPECT_EQ(used, 2);
  // step 1: A1 row 2 + floor(1.5) = 3 (idle), B1 row 11 + floor(1.5 * 2 / 3) = 12 (g1).
  EXPECT_NEAR(to_touch(1, 0), 0.45, 1e-6);
}

TEST(Metrics, AccuracyAtTouch) {
  const Case c = HandCase();
  const TouchAccuracy t = AccuracyAtTouch(c.s, c.l);
  EXPECT_EQ(t.instances, 3);
  EXPECT_DOUBLE_EQ(t.accuracy, 2.0 / 3);
  EXPECT_DOUBLE_EQ(t.per_subject[0], 0.5);
  EXPECT_DOUBLE_EQ(t.per_subject[1], 1.0);
}

TEST(Metrics, LikelihoodShapeIsChecked) {
  const Case c = HandCase();
  EXPECT_THROW(AccuracyAtTouch(c.s, Eigen::MatrixXf::Zero(3, 3)), InputError);
  Eigen::MatrixXf nan = c.l;
  nan(4, 1) = std::nanf("");
  EXPECT_THROW(AccuracyBeforeTouch(c.s, nan), InputError);
}

TEST(Metrics, PairedTTestOnTrueClassLikelihoodMatchesScipy) {
  HANDPOSE_REQUIRE_PYTHON_MODULE("scipy");
  Rng rng(5);
  const int n = 300, classes = 4;
  Eigen::MatrixXf a(n, classes), b(n, classes);
  std::vector<std::int32_t> labels;
  for (int i = 0; i < n; ++i) {
    labels.push_back(rng.UniformInt(0, classes - 1));
    for (int c = 0; c < classes; ++c) {
      a(i, c) = static_cast<float>(rng.Uniform());
      b(i, c) = static_cast<float>(rng.Uniform());
    }
    a(i, labels.back()) += 0.1f;  // a slightly better
    a.row(i) /= a.row(i).sum();
    b.row(i) /= b.row(i).sum();
  }
  const report::TTestResult ours = CompareTrueClassLikelihood(a, b, labels);
  testing::TempDir dir;
  {
    std::ofstream f(dir / "data.txt");
    for (int i = 0; i < n; ++i) {
      f << labels[static_cast<std::size_t>(i)];
      for (int c = 0; c < classes; ++c) f << ' ' << fmt::format("{:.9g}", a(i, c));
      for (int c = 0; c < classes; ++c) f << ' ' << fmt::format("{:.9g}", b(i, c));
      f << '\n';
    }
  }
  const std::string script = fmt::format(
      "import numpy as np, scipy.stats as st\n"
      "d = np.loadtxt('{}')\n"
      "lab = d[:, 0].astype(int); A = d[:, 1:{}]; B = d[:, {}:]\n"
      "r = st.ttest_rel(A[np.arange(len(lab)), lab], B[np.arange(len(lab)), lab])\n"
      "print(repr(r.statistic), repr(r.pvalue))\n",
      (dir / "data.txt").string(), 1 + classes, 1 + classes);
  testing::WriteText(dir / "t.py", script);
  const auto res = testing::RunProcess({testing::DebianPython(), (dir / "t.py").string()});
  ASSERT_EQ(res.exit_code, 0) << res.err;
  double t = 0, p = 0;
  ASSERT_EQ(std::sscanf(res.out.c_str(), "%lf %lf", &t, &p), 2) << res.out;
  EXPECT_NEAR(ours.t, t, 1e-6 * std::max(1.0, std::abs(t)));
  EXPECT_NEAR(ours.p_two_sided, p, 1e-6 * std::max(1e-12, p) + 1e-12);
  EXPECT_GT(ours.t, 0);
  EXPECT_EQ(ours.dof, n - 1);
}

}  // namespace HANDPOSE_TEST_FILE_ID
}  // namespace
}  // namespace handpose::eval
