// The polynomial design's block structure (docs/estimation.md, "Fitting speed"): rows with the
// same contact flags form a block in which every flag and every lifted finger's coordinates
// are constant, so each of the F monomials is a constant times one of a few distinct
// monomials of the inputs that vary in the block (<= 45 of 136 for five contacts). A
// Householder QR of each block's distinct columns gives an equivalent system S X = C with
// S^T S = A^T A and S^T C = A^T B (orthogonal transformations only: no normal equations, the
// conditioning is A's), of sum-of-block-ranks rows instead of N.
#pragma once

#include <Eigen/Core>

#include "handpose/estimation/encoding.hpp"

namespace handpose::estimation::detail {

struct ReducedSystem {
  Eigen::MatrixXd s;  // R x F
  Eigen::MatrixXd c;  // R x (columns of the targets)
};

// inputs N x 15 (rows are u), targets N x k. Works for any inputs (a block without constant
// inputs keeps all F columns; a block with no more rows than columns is copied as it is).
ReducedSystem ReduceByContactBlocks(Encoding encoding, const Eigen::MatrixXd& inputs, const Eigen::MatrixXd& targets);

}  // namespace handpose::estimation::detail
