// The least-squares fit against independent solutions: numpy.linalg.lstsq (Debian python3,
// exchanged through CSV files), a Jacobi SVD of the full design written here, normal
// equations for the ridge; the minimum-norm property; exact recovery of a known quadratic
// model; wrap-around handling; the robust loss against gross outliers.
#include <cmath>
#include <fstream>
#include <numbers>

#include <Eigen/SVD>
#include <gtest/gtest.h>

#include "fit_test_data.hpp"
#include "handpose/core/error.hpp"
#include "handpose/core/units.hpp"
#include "handpose/estimation/least_squares.hpp"
#include "handpose/estimation/polynomial_encoder.hpp"
#include "testing/testing.hpp"

namespace handpose::estimation {
namespace {
namespace HANDPOSE_TEST_FILE_ID {

const std::vector<std::uint8_t> kMasks = {0b11111, 0b00011, 0b00111, 0b01011, 0b11110};

void WriteCsv(const std::filesystem::path& path, const Eigen::MatrixXd& m) {
  std::ofstream out(path);
  out.precision(17);
  for (Eigen::Index r = 0; r < m.rows(); ++r) {
    for (Eigen::Index c = 0; c < m.cols(); ++c) out << (c ? "," : "") << m(r, c);
    out << "\n";
  }
}

Eigen::MatrixXd ReadCsv(const std::filesystem::path& path) {
  std::ifstream in(path);
  std::vector<std::vector<double>> rows;
  std::string line;
  while (std::getline(in, line)) {
    std::vector<double> row;
    std::stringstream ss(line);
    std::string cell;
    while (std::getline(ss, cell, ',')) row.push_back(std::stod(cell));
    rows.push_back(row);
  }
  Eigen::MatrixXd m(rows.size(), rows.empty() ? 0 : rows[0].size());
  for (std::size_t r = 0; r < rows.size(); ++r)
    for (std::size_t c = 0; c < rows[r].size(); ++c) m(r, c) = rows[r][c];
  return m;
}

TEST(LeastSquares, MatchesNumpyLstsqOnRankDeficientDesign) {
  HANDPOSE_REQUIRE_PYTHON_MODULE("numpy");
  const Eigen::MatrixXd a = DesignMatrix(Encoding::kQuadratic, test::RandomInputs(300, kMasks, 5));
  Rng rng(9);
  Eigen::MatrixXd b(a.rows(), 4);
  for (Eigen::Index i = 0; i < b.size(); ++i) b.data()[i] = rng.Normal();
  testing::TempDir tmp;
  WriteCsv(tmp / "a.csv", a);
  WriteCsv(tmp / "b.csv", b);
  const std::string script =
      "import numpy as np, sys\n"
      "a = np.loadtxt(sys.argv[1] + '/a.csv', delimiter=',')\n"
      "b = np.loadtxt(sys.argv[1] + '/b.csv', delimiter=',')\n"
      "x, res, rank, s = np.linalg.lstsq(a, b, rcond=None)\n"
      "np.savetxt(sys.argv[1] + '/x.csv', x, delimiter=',', fmt='%.17g')\n"
      "print(rank)\n";
  testing::WriteText(tmp / "lstsq.py", script);
  const auto run = testing::RunProcess({testing::DebianPython(), (tmp / "lstsq.py").string(), tmp.path().string()});
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const Eigen::MatrixXd x_numpy = ReadCsv(tmp / "x.csv");
  const LeastSquaresSolution ours = SolveLeastSquares(a, b);
  EXPECT_EQ(ours.rank, std::stoi(run.out));
  EXPECT_LT(ours.rank, a.cols());  // the design really is rank-deficient
  ASSERT_EQ(x_numpy.rows(), ours.x.rows());
  EXPECT_LT((ours.x - x_numpy).norm(), 1e-8 * (1.0 + x_numpy.norm())) << (ours.x - x_numpy).norm();
}

TEST(LeastSquares, MinimumNormAgainstFullSvdAndNullSpace) {
  const Eigen::MatrixXd a = DesignMatrix(Encoding::kQuadratic, test::RandomInputs(200, kMasks, 6));
  Rng rng(2);
  Eigen::VectorXd b(a.rows());
  for (Eigen::Index i = 0; i < b.size(); ++i) b[i] = rng.Normal();
  const LeastSquaresSolution ours = SolveLeastSquares(a, b);
  // Independent: pseudo-inverse from a Jacobi SVD of A itself (no QR step).
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(a, Eigen::ComputeThinU | Eigen::ComputeThinV);
  const auto& s = svd.singularValues();
  Eigen::VectorXd x_ref = Eigen::VectorXd::Zero(a.cols());
  int rank = 0;
  for (Eigen::Index i = 0; i < s.size(); ++i) {
    if (s[i] > s[0] * 1e-10) {
      x_ref += svd.matrixV().col(i) * (svd.matrixU().col(i).dot(b) / s[i]);
      ++rank;
    }
  }
  EXPECT_EQ(ours.rank, rank);
  EXPECT_NEAR(ours.condition_number, s[0] / s[rank - 1], 1e-6 * ours.condition_number);
  EXPECT_LT((ours.x - x_ref).norm(), 1e-8 * x_ref.norm());
  // s_i and s_i^2 are identical columns, so e(s_i) - e(s_i*s_i) is in the null space:
  // the minimum-norm solution has no component along it, and adding it keeps the
  // residual but grows the norm.
  const auto names = FeatureNames(Encoding::kQuadratic);
  const auto index = [&](const std::string& n) { return std::find(names.begin(), names.end(), n) - names.begin(); };
  Eigen::VectorXd null = Eigen::VectorXd::Zero(a.cols());
  null[index("s3")] = 1.0;
  null[index("s3*s3")] = -1.0;
  ASSERT_LT((a * null).norm(), 1e-12);
  EXPECT_NEAR(ours.x.col(0).dot(null), 0.0, 1e-9);
  const Eigen::VectorXd moved = ours.x.col(0) + 0.3 * null;
  EXPECT_NEAR((a * moved - b).norm(), (a * ours.x - b).norm(), 1e-9);
  EXPECT_GT(moved.norm(), ours.x.norm());
}

TEST(LeastSquares, RidgeMatchesNormalEquationsWithFreeIntercept) {
  const Eigen::MatrixXd a = DesignMatrix(Encoding::kLinear, test::RandomInputs(150, {0b11111}, 7)).leftCols(11);
  Rng rng(4);
  Eigen::VectorXd b(a.rows());
  for (Eigen::Index i = 0; i < b.size(); ++i) b[i] = 3.0 + rng.Normal();
  LeastSquaresOptions options;
  options.ridge_lambda = 2.5;
  const LeastSquaresSolution ours = SolveLeastSquares(a, b, options);
  // x1, y1 are 0 for the leftmost (thumb here is not always leftmost), so the design may be
  // rank-deficient; the ridge system is still regular apart from the intercept direction.
  Eigen::MatrixXd penalty = options.ridge_lambda * Eigen::MatrixXd::Identity(a.cols(), a.cols());
  penalty(0, 0) = 0.0;
  const Eigen::VectorXd x_ref = (a.transpose() * a + penalty).ldlt().solve(a.transpose() * b);
  EXPECT_LT((ours.x - x_ref).norm(), 1e-8 * x_ref.norm());
  options.ridge_lambda = -1;
  EXPECT_THROW(SolveLeastSquares(a, b, options), Error);
  EXPECT_THROW(SolveLeastSquares(a, b.head(3)), Error);
}

TEST(PolynomialEncoder, RecoversAnExactQuadraticModel) {
  const Eigen::MatrixXd inputs = test::RandomInputs(600, kMasks, 11);
  const Eigen::MatrixXd test_inputs = test::RandomInputs(100, kMasks, 12);
  Rng rng(13);
  const int dofs = 6;
  Eigen::MatrixXd c_true(dofs, 136);
  for (Eigen::Index i = 0; i < c_true.size(); ++i) c_true.data()[i] = rng.Normal(0, 0.2);
  const PolynomialEncoder truth(Encoding::kQuadratic, c_true, std::vector<bool>(dofs, false), Eigen::VectorXd::Zero(dofs));
  EncoderFitSummary summary;
  const PolynomialEncoder fit = PolynomialEncoder::Fit(inputs, truth.EvaluateBatch(inputs),
                                                       std::vector<bool>(dofs, false), {}, &summary);
  EXPECT_LT(summary.numerical_rank, 136);
  EXPECT_LT(summary.train_rmse.maxCoeff(), 1e-9);
  // Coefficients differ by a null-space component; predictions must not.
  EXPECT_GT((fit.coefficients() - c_true).norm(), 1e-3);
  EXPECT_LT((fit.EvaluateBatch(test_inputs) - truth.EvaluateBatch(test_inputs)).cwiseAbs().maxCoeff(), 1e-8);
  Eigen::VectorXd one(dofs);
  fit.Evaluate(test_inputs.row(0).transpose(), one);
  EXPECT_LT((one.transpose() - truth.EvaluateBatch(test_inputs.topRows(1))).norm(), 1e-8);
}

TEST(PolynomialEncoder, WrappingTargetsAreNotAveragedToZero) {
  const Eigen::MatrixXd inputs = test::RandomInputs(400, {0b11111, 0b00111}, 21);
  // Yaw around +-180 deg: half the samples just below +pi, half just above -pi.
  Eigen::MatrixXd targets(inputs.rows(), 2);
  for (Eigen::Index i = 0; i < inputs.rows(); ++i) {
    const double yaw = std::numbers::pi - 0.05 + 0.04 * inputs(i, 2);  // crosses pi
    targets(i, 0) = WrapAngleRad(yaw);
    targets(i, 1) = WrapAngleRad(yaw);  // same values, but not marked as wrapping
  }
  ASSERT_GT((targets.col(0).array() < 0).count(), 20);
  ASSERT_GT((targets.col(0).array() > 0).count(), 20);
  EncoderFitSummary summary;
  const PolynomialEncoder fit = PolynomialEncoder::Fit(inputs, targets, {true, false}, {}, &summary);
  const Eigen::MatrixXd pred = fit.EvaluateBatch(inputs);
  double worst_wrapped = 0, worst_naive = 0;
  for (Eigen::Index i = 0; i < inputs.rows(); ++i) {
    worst_wrapped = std::max(worst_wrapped, std::abs(WrapAngleRad(pred(i, 0) - targets(i, 0))));
    worst_naive = std::max(worst_naive, std::abs(WrapAngleRad(pred(i, 1) - targets(i, 0))));
    EXPECT_GT(std::abs(pred(i, 0)), 2.9) << "wrapped output near 0 deg at sample " << i;
  }
  EXPECT_LT(worst_wrapped, 1e-9);  // linear in x2 after unwrapping: exactly representable
  EXPECT_GT(worst_naive, 1.0);     // the unmarked copy shows what the unwrapping prevents
  EXPECT_LT(summary.train_rmse[0], 1e-9);
  EXPECT_GT(std::abs(fit.wrap_center()[0]), 3.0);
}

TEST(PolynomialEncoder, RobustLossResistsGrossOutliers) {
  const Eigen::MatrixXd inputs = test::RandomInputs(400, {0b11111}, 31);
  Rng rng(32);
  Eigen::MatrixXd targets(inputs.rows(), 1);
  for (Eigen::Index i = 0; i < inputs.rows(); ++i)
    targets(i, 0) = 1.0 + 0.5 * inputs(i, 2) - 0.3 * inputs(i, 5) + rng.Normal(0, 0.01);
  Eigen::MatrixXd corrupted = targets;
  for (Eigen::Index i = 0; i < inputs.rows(); i += 10) corrupted(i, 0) += 5.0;  // 10 % outliers
  EncoderFitOptions options;
  options.encoding = Encoding::kLinear;
  const auto plain = PolynomialEncoder::Fit(inputs, corrupted, {false}, options);
  for (RobustLoss loss : {RobustLoss::kHuber, RobustLoss::kCauchy}) {
    options.robust = loss;
    const auto robust = PolynomialEncoder::Fit(inputs, corrupted, {false}, options);
    const double err_plain = (plain.EvaluateBatch(inputs) - targets).cwiseAbs().mean();
    const double err_robust = (robust.EvaluateBatch(inputs) - targets).cwiseAbs().mean();
    EXPECT_LT(err_robust, 0.5 * err_plain) << RobustLossName(loss);
  }
  options.ridge_lambda = 1.0;
  EXPECT_THROW(PolynomialEncoder::Fit(inputs, corrupted, {false}, options), ConfigError);
}

// The block-reduced fit (block_reduction.hpp) against two independent solutions of the whole
// design: numpy.linalg.lstsq and the QR + SVD of all N x F rows; plus its rank.
TEST(PolynomialEncoder, BlockReducedFitMatchesNumpyLstsqOfTheDesign) {
  HANDPOSE_REQUIRE_PYTHON_MODULE("numpy");
  // Ten finger combinations as in the thesis, the thesis's 48 DOFs.
  const std::vector<std::uint8_t> masks = {0b11111, 0b01111, 0b11110, 0b00111, 0b01011,
                                           0b00011, 0b00101, 0b00110, 0b10001, 0b01110};
  const Eigen::MatrixXd inputs = test::RandomInputs(1500, masks, 21);
  Rng rng(22);
  Eigen::MatrixXd targets(inputs.rows(), 48);
  for (Eigen::Index i = 0; i < targets.size(); ++i) targets.data()[i] = rng.Normal();
  const std::vector<bool> wraps(48, false);
  EncoderFitSummary blocks_summary, whole_summary;
  const auto blocks = PolynomialEncoder::Fit(inputs, targets, wraps, {}, &blocks_summary);
  EncoderFitOptions whole_options;
  whole_options.block_reduction = false;
  const auto whole = PolynomialEncoder::Fit(inputs, targets, wraps, whole_options, &whole_summary);

  testing::TempDir tmp;
  WriteCsv(tmp / "a.csv", DesignMatrix(Encoding::kQuadratic, inputs));
  WriteCsv(tmp / "b.csv", targets);
  testing::WriteText(tmp / "lstsq.py",
                     "import numpy as np, sys\n"
                     "a = np.loadtxt(sys.argv[1] + '/a.csv', delimiter=',')\n"
                     "b = np.loadtxt(sys.argv[1] + '/b.csv', delimiter=',')\n"
                     "x, res, rank, s = np.linalg.lstsq(a, b, rcond=None)\n"
                     "np.savetxt(sys.argv[1] + '/x.csv', x, delimiter=',', fmt='%.17g')\n"
                     "print(rank)\n");
  const auto run = testing::RunProcess({testing::DebianPython(), (tmp / "lstsq.py").string(), tmp.path().string()});
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const Eigen::MatrixXd x_numpy = ReadCsv(tmp / "x.csv");  // F x 48
  ASSERT_EQ(x_numpy.rows(), 136);
  EXPECT_EQ(blocks_summary.numerical_rank, std::stoi(run.out));
  EXPECT_EQ(blocks_summary.numerical_rank, whole_summary.numerical_rank);
  EXPECT_LT(blocks_summary.numerical_rank, 136);  // rank-deficient, as every real design
  EXPECT_NEAR(blocks_summary.condition_number, whole_summary.condition_number, 1e-6 * whole_summary.condition_number);
  const Eigen::MatrixXd x_blocks = blocks.coefficients().transpose();
  EXPECT_LT((x_blocks - x_numpy).norm(), 1e-9 * x_numpy.norm()) << (x_blocks - x_numpy).norm();
  EXPECT_LT((blocks.coefficients() - whole.coefficients()).norm(), 1e-9 * whole.coefficients().norm());
  EXPECT_LT((blocks_summary.train_rmse - whole_summary.train_rmse).cwiseAbs().maxCoeff(), 1e-12);
}

// Minimum norm on a rank-deficient design: the block-reduced coefficients have no component
// in the design's null space (from a Jacobi SVD of the whole design, computed here), and
// moving along it keeps the residual and grows the norm.
TEST(PolynomialEncoder, BlockReducedFitIsTheMinimumNormSolution) {
  // Three combinations only: many more null directions than the flags' s_i = s_i^2.
  const Eigen::MatrixXd inputs = test::RandomInputs(400, {0b00011, 0b00111, 0b10001}, 23);
  Rng rng(24);
  Eigen::MatrixXd targets(inputs.rows(), 3);
  for (Eigen::Index i = 0; i < targets.size(); ++i) targets.data()[i] = rng.Normal();
  const auto fit = PolynomialEncoder::Fit(inputs, targets, std::vector<bool>(3, false), {});
  const Eigen::MatrixXd a = DesignMatrix(Encoding::kQuadratic, inputs);
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(a, Eigen::ComputeFullV);
  const auto& sv = svd.singularValues();
  int rank = 0;
  while (rank < sv.size() && sv[rank] > sv[0] * 1e-10) ++rank;
  ASSERT_LT(rank, 100);  // far from full rank (136)
  const Eigen::MatrixXd null = svd.matrixV().rightCols(a.cols() - rank);
  ASSERT_LT((a * null).norm(), 1e-8 * sv[0]);
  const Eigen::MatrixXd x = fit.coefficients().transpose();  // F x 3
  EXPECT_LT((null.transpose() * x).norm(), 1e-9 * x.norm());
  // The residual is the least-squares one: A^T (A x - b) = 0.
  EXPECT_LT((a.transpose() * (a * x - targets)).norm(), 1e-8 * (a.transpose() * targets).norm());
  const Eigen::MatrixXd moved = x + null.col(0) * Eigen::RowVectorXd::Constant(3, 0.2);
  EXPECT_NEAR((a * moved - targets).norm(), (a * x - targets).norm(), 1e-8 * targets.norm());
  EXPECT_GT(moved.norm(), x.norm() + 1e-3);
}

TEST(PolynomialEncoder, BadInputIsReported) {
  Eigen::MatrixXd inputs = test::RandomInputs(20, {0b11111}, 1);
  Eigen::MatrixXd targets = Eigen::MatrixXd::Zero(20, 2);
  EXPECT_THROW(PolynomialEncoder::Fit(inputs, targets.topRows(5), {false, false}, {}), InputError);
  EXPECT_THROW(PolynomialEncoder::Fit(inputs, targets, {false}, {}), InputError);
  targets(3, 1) = std::nan("");
  try {
    PolynomialEncoder::Fit(inputs, targets, {false, false}, {});
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("sample 3"), std::string::npos) << e.what();
  }
  EXPECT_THROW(PolynomialEncoder::Fit(Eigen::MatrixXd(0, 15), Eigen::MatrixXd(0, 2), {false, false}, {}), InputError);
}

}  // namespace HANDPOSE_TEST_FILE_ID
}  // namespace
}  // namespace handpose::estimation
