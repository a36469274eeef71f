// One polynomial of u per DOF (thesis §4.2: q_n(u) = phi(u) . c_n), all DOFs fitted with
// one factorisation. Wrapping angles (root yaw/roll) are unwrapped around their circular
// mean before fitting and wrapped to (-pi, pi] on output, so 179 deg and -179 deg never
// average to 0. Units: whatever the targets have (rad / cm); u as in encoding.hpp.
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>

#include "handpose/estimation/encoding.hpp"

namespace handpose::estimation {

enum class RobustLoss { kNone, kHuber, kCauchy };
std::string_view RobustLossName(RobustLoss loss);    // "none", "huber", "cauchy"
RobustLoss ParseRobustLoss(std::string_view name);    // throws ConfigError

struct EncoderFitOptions {
  Encoding encoding = Encoding::kQuadratic;
  double ridge_lambda = 0.0;  // 0: minimum-norm least squares
  double rcond = -1.0;        // see LeastSquaresOptions
  // Robust refinement with Ceres (LM) from the least-squares solution, per DOF, in the
  // design's row space; loss scale = 1.4826 MAD of the LS residuals x 1.345 (Huber) or
  // x 2.385 (Cauchy). Not combinable with a ridge.
  RobustLoss robust = RobustLoss::kNone;
  // Least squares on the design's contact-flag blocks (block_reduction.hpp): the same
  // minimum-norm solution (to rounding) at a fraction of the cost. false: one QR + SVD of
  // the whole N x F design (the reference the tests and bench_fit compare against). Used for
  // ridge = 0 only (the free intercept of the ridge needs the whole design).
  bool block_reduction = true;
  int robust_max_iterations = 50;
  std::string Validate() const;  // "" if valid, else the reason
};

struct EncoderFitSummary {
  int num_samples = 0;
  int num_features = 0;
  int numerical_rank = 0;         // of the N x F design; < F is the normal case here
  double condition_number = 0.0;  // of the retained part
  Eigen::VectorXd train_rmse;     // per DOF, DOF units (rad / cm), wrapped for wrapping DOFs
  double fit_s = 0.0;
  std::string BriefReport() const;
};

class PolynomialEncoder {
 public:
  PolynomialEncoder() = default;
  // coefficients: n_dof x NumFeatures(encoding); wrap_center: per DOF (ignored where !wraps).
  PolynomialEncoder(Encoding encoding, Eigen::MatrixXd coefficients, std::vector<bool> wraps,
                    Eigen::VectorXd wrap_center);

  // inputs N x 15 (rows are u), targets N x n_dof. Throws InputError on size mismatch,
  // no samples or non-finite values; ConfigError for invalid options.
  static PolynomialEncoder Fit(const Eigen::MatrixXd& inputs, const Eigen::MatrixXd& targets,
                               const std::vector<bool>& wraps, const EncoderFitOptions& options,
                               EncoderFitSummary* summary = nullptr);

  // One pose; allocates nothing. `dofs` has num_dofs() entries.
  void Evaluate(const Eigen::Ref<const Eigen::VectorXd>& u, Eigen::Ref<Eigen::VectorXd> dofs) const;
  Eigen::MatrixXd EvaluateBatch(const Eigen::MatrixXd& inputs) const;  // N x n_dof

  Encoding encoding() const { return encoding_; }
  int num_dofs() const { return static_cast<int>(coefficients_.rows()); }
  int num_features() const { return static_cast<int>(coefficients_.cols()); }
  const Eigen::MatrixXd& coefficients() const { return coefficients_; }  // n_dof x F
  const std::vector<bool>& wraps() const { return wraps_; }
  const Eigen::VectorXd& wrap_center() const { return wrap_center_; }

 private:
  Encoding encoding_ = Encoding::kQuadratic;
  Eigen::MatrixXd coefficients_;
  std::vector<bool> wraps_;
  Eigen::VectorXd wrap_center_;
  std::vector<int> wrap_dofs_;
};

}  // namespace handpose::estimation
