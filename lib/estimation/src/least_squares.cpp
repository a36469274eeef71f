#include "handpose/estimation/least_squares.hpp"

#include <algorithm>
#include <limits>
#include <string>

#include <Eigen/QR>
#include <Eigen/SVD>

#include "handpose/core/error.hpp"

namespace handpose::estimation {
namespace {

// SVD-based solve of min ||A X - B||^2 + ridge ||X||^2 (all coefficients penalised).
// rcond_rows: the N of numpy's default rcond (A's rows, also when `a` is a reduced system).
LeastSquaresSolution SolvePenalisedAll(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b, double ridge,
                                       double rcond, Eigen::Index rcond_rows) {
  const Eigen::Index n = a.rows(), f = a.cols();
  // Reduce to the F x F triangle first: the SVD then costs O(F^3) instead of O(N F^2)
  // and the blocked QR does the O(N F^2) part at level-3 speed. ||A X - B|| and
  // ||R X - Q^T B|| differ by a constant, so both have the same (minimum-norm) solutions.
  Eigen::MatrixXd r, qtb;
  if (n > f) {
    Eigen::HouseholderQR<Eigen::MatrixXd> qr(a);
    r = qr.matrixQR().topRows(f).triangularView<Eigen::Upper>();
    Eigen::MatrixXd full = b;
    full.applyOnTheLeft(qr.householderQ().adjoint());
    qtb = full.topRows(f);
  } else {
    r = a;
    qtb = b;
  }
  Eigen::BDCSVD<Eigen::MatrixXd> svd(r, Eigen::ComputeThinU | Eigen::ComputeThinV);
  const Eigen::VectorXd& s = svd.singularValues();
  if (rcond < 0) rcond = std::numeric_limits<double>::epsilon() * static_cast<double>(std::max(rcond_rows, f));
  const double s_max = s.size() > 0 ? s[0] : 0.0;
  LeastSquaresSolution out;
  out.singular_values = s;
  Eigen::VectorXd filter = Eigen::VectorXd::Zero(s.size());
  for (Eigen::Index i = 0; i < s.size(); ++i) {
    if (s_max > 0 && s[i] > rcond * s_max) {
      filter[i] = s[i] / (s[i] * s[i] + ridge);
      ++out.rank;
    }
  }
  out.condition_number = out.rank > 0 ? s_max / s[out.rank - 1] : std::numeric_limits<double>::infinity();
  out.x = svd.matrixV() * (filter.asDiagonal() * (svd.matrixU().transpose() * qtb));
  out.row_space = svd.matrixV().leftCols(out.rank);
  return out;
}

}  // namespace

LeastSquaresSolution SolveLeastSquares(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b,
                                       const LeastSquaresOptions& options) {
  if (a.rows() == 0 || a.cols() == 0) throw Error("least squares: expected a non-empty design matrix");
  if (a.rows() != b.rows())
    throw Error("least squares: design has " + std::to_string(a.rows()) + " rows, targets " +
                std::to_string(b.rows()));
  if (!a.allFinite() || !b.allFinite()) throw Error("least squares: expected finite design and targets");
  if (!(options.ridge_lambda >= 0)) throw Error("least squares: ridge lambda must be >= 0");
  const int c = options.unpenalized_column;
  if (options.ridge_lambda == 0 || c < 0) return SolvePenalisedAll(a, b, options.ridge_lambda, options.rcond, a.rows());

  if (c >= a.cols()) throw Error("least squares: unpenalized column out of range");
  const double value = a(0, c);
  if (value == 0 || (a.col(c).array() != value).any())
    throw Error("least squares: the unpenalized column must be a non-zero constant");
  // An unpenalised intercept is the same as ridge on centred columns and targets.
  Eigen::MatrixXd rest(a.rows(), a.cols() - 1);
  rest << a.leftCols(c), a.rightCols(a.cols() - c - 1);
  const Eigen::RowVectorXd mean_a = rest.colwise().mean();
  const Eigen::RowVectorXd mean_b = b.colwise().mean();
  rest.rowwise() -= mean_a;
  LeastSquaresSolution inner =
      SolvePenalisedAll(rest, b.rowwise() - mean_b, options.ridge_lambda, options.rcond, rest.rows());
  LeastSquaresSolution out;
  out.rank = inner.rank + 1;
  out.condition_number = inner.condition_number;
  out.singular_values = inner.singular_values;
  out.x.resize(a.cols(), b.cols());
  out.x.topRows(c) = inner.x.topRows(c);
  out.x.bottomRows(a.cols() - c - 1) = inner.x.bottomRows(a.cols() - c - 1);
  out.x.row(c) = (mean_b - mean_a * inner.x) / value;
  out.row_space = Eigen::MatrixXd::Zero(a.cols(), out.rank);
  out.row_space(c, 0) = 1.0;
  out.row_space.block(0, 1, c, inner.rank) = inner.row_space.topRows(c);
  out.row_space.block(c + 1, 1, a.cols() - c - 1, inner.rank) = inner.row_space.bottomRows(a.cols() - c - 1);
  return out;
}

LeastSquaresSolution SolveReducedLeastSquares(const Eigen::MatrixXd& s, const Eigen::MatrixXd& c,
                                              Eigen::Index original_rows, const LeastSquaresOptions& options) {
  if (s.rows() == 0 || s.cols() == 0) throw Error("least squares: expected a non-empty reduced system");
  if (s.rows() != c.rows())
    throw Error("least squares: reduced system has " + std::to_string(s.rows()) + " rows, targets " +
                std::to_string(c.rows()));
  if (!(options.ridge_lambda >= 0)) throw Error("least squares: ridge lambda must be >= 0");
  if (options.ridge_lambda > 0 && options.unpenalized_column >= 0)
    throw Error("least squares: a reduced system cannot leave a column unpenalised (use the design)");
  return SolvePenalisedAll(s, c, options.ridge_lambda, options.rcond, std::max(original_rows, s.rows()));
}

}  // namespace handpose::estimation
