// Rank-revealing linear least squares for many right-hand sides at once: a Householder QR
// of A (N x F), then an SVD of the small F x F factor R. Returns the minimum-norm solution
// (what numpy.linalg.lstsq returns), or a ridge solution, plus rank and condition number.
#pragma once

#include <Eigen/Core>

namespace handpose::estimation {

struct LeastSquaresOptions {
  double ridge_lambda = 0.0;  // >= 0; 0: minimum-norm least squares.
  // Singular values <= rcond * s_max are treated as zero; < 0: eps * max(N, F) (numpy's default).
  double rcond = -1.0;
  // With ridge_lambda > 0 the coefficient of this column is not shrunk (it must be a constant
  // column: the encodings' intercept). -1: every coefficient is shrunk.
  int unpenalized_column = 0;
};

struct LeastSquaresSolution {
  Eigen::MatrixXd x;                // F x (columns of B)
  int rank = 0;                     // singular values kept
  double condition_number = 0.0;    // s_max / smallest kept s
  Eigen::VectorXd singular_values;  // of A, descending
  Eigen::MatrixXd row_space;        // F x rank: right singular vectors kept (a basis of A's row space)
};

// min ||A X - B||_F^2 + ridge ||X||^2. Throws handpose::Error on size mismatch, an empty A,
// a non-finite entry or a negative ridge.
LeastSquaresSolution SolveLeastSquares(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b,
                                       const LeastSquaresOptions& options = {});

// The same solution of min ||A X - B|| from an equivalent smaller system S X = C (S^T S =
// A^T A, S^T C = A^T B, S obtained from A by orthogonal transformations, e.g. stacked R
// factors of row blocks): singular values, rank, condition number and row space are A's.
// original_rows = N of A, for the default rcond. Ridge only with unpenalized_column = -1
// (the free intercept needs A's column means); throws Error otherwise.
LeastSquaresSolution SolveReducedLeastSquares(const Eigen::MatrixXd& s, const Eigen::MatrixXd& c,
                                              Eigen::Index original_rows, const LeastSquaresOptions& options = {});

}  // namespace handpose::estimation
