#include "handpose/estimation/polynomial_encoder.hpp"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>

#include <ceres/ceres.h>
#include <fmt/format.h>

#include "handpose/core/error.hpp"
#include "handpose/core/threads.hpp"
#include "handpose/core/units.hpp"
#include "handpose/estimation/least_squares.hpp"
#include "handpose/estimation/pose_layout.hpp"
#include "handpose/estimation/quadratic_kernel.hpp"
#include "block_reduction.hpp"

namespace handpose::estimation {

std::string_view RobustLossName(RobustLoss loss) {
  switch (loss) {
    case RobustLoss::kNone: return "none";
    case RobustLoss::kHuber: return "huber";
    case RobustLoss::kCauchy: return "cauchy";
  }
  return "?";
}

RobustLoss ParseRobustLoss(std::string_view name) {
  if (name == "none" || name.empty()) return RobustLoss::kNone;
  if (name == "huber") return RobustLoss::kHuber;
  if (name == "cauchy") return RobustLoss::kCauchy;
  throw ConfigError("robust: expected none, huber or cauchy, got '" + std::string(name) + "'");
}

std::string EncoderFitOptions::Validate() const {
  if (!(ridge_lambda >= 0) || !std::isfinite(ridge_lambda)) return "ridge must be a finite value >= 0";
  if (robust != RobustLoss::kNone && ridge_lambda > 0) return "choose either a ridge or a robust loss, not both";
  if (robust_max_iterations < 1) return "robust_max_iterations must be >= 1";
  return "";
}

std::string EncoderFitSummary::BriefReport() const {
  // The per-DOF RMSEs mix rad and cm, so the log gives their range, not a mean across units.
  const double lo = train_rmse.size() > 0 ? train_rmse.minCoeff() : 0.0;
  const double hi = train_rmse.size() > 0 ? train_rmse.maxCoeff() : 0.0;
  return fmt::format("{} samples x {} features: numerical rank {}, condition {:.3g}, training RMSE per DOF {:.4g} .. {:.4g} "
                     "(rad or cm), {:.3f} s",
                     num_samples, num_features, numerical_rank, condition_number, lo, hi, fit_s);
}

PolynomialEncoder::PolynomialEncoder(Encoding encoding, Eigen::MatrixXd coefficients, std::vector<bool> wraps,
                                     Eigen::VectorXd wrap_center)
    : encoding_(encoding), coefficients_(std::move(coefficients)), wraps_(std::move(wraps)),
      wrap_center_(std::move(wrap_center)) {
  if (coefficients_.cols() != NumFeatures(encoding_))
    throw InputError("polynomial encoder: expected " + std::to_string(NumFeatures(encoding_)) + " coefficients per DOF for " +
                     std::string(EncodingName(encoding_)) + ", got " + std::to_string(coefficients_.cols()));
  if (static_cast<Eigen::Index>(wraps_.size()) != coefficients_.rows() || wrap_center_.size() != coefficients_.rows())
    throw InputError("polynomial encoder: wrap mask/centres must have one entry per DOF");
  for (int d = 0; d < num_dofs(); ++d)
    if (wraps_[d]) wrap_dofs_.push_back(d);
}

namespace {

// Residual phi_i . w - y_i in the row-space coordinates w (c = V w).
class LinearResidual final : public ceres::CostFunction {
 public:
  LinearResidual(const double* row, double target, int size) : row_(row), target_(target) {
    set_num_residuals(1);
    mutable_parameter_block_sizes()->push_back(size);
  }
  bool Evaluate(double const* const* parameters, double* residuals, double** jacobians) const override {
    const int n = parameter_block_sizes()[0];
    double r = -target_;
    for (int k = 0; k < n; ++k) r += row_[k] * parameters[0][k];
    residuals[0] = r;
    if (jacobians != nullptr && jacobians[0] != nullptr) std::copy(row_, row_ + n, jacobians[0]);
    return true;
  }

 private:
  const double* row_;
  double target_;
};

double UpperMedian(std::vector<double> v) {
  if (v.empty()) return 0.0;
  const auto mid = v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2);
  std::nth_element(v.begin(), mid, v.end());
  return *mid;
}

void RobustRefine(const Eigen::MatrixXd& design, const Eigen::MatrixXd& targets, const LeastSquaresSolution& ls,
                  const EncoderFitOptions& options, Eigen::MatrixXd* coefficients) {
  const Eigen::MatrixXd& v = ls.row_space;  // F x r
  const int r = static_cast<int>(v.cols());
  // Row-major so each residual reads one contiguous row.
  const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> psi = design * v;
  for (Eigen::Index d = 0; d < targets.cols(); ++d) {
    Eigen::VectorXd w = v.transpose() * coefficients->col(d);
    const Eigen::VectorXd residual = psi * w - targets.col(d);
    std::vector<double> abs_res(residual.size());
    for (Eigen::Index i = 0; i < residual.size(); ++i) abs_res[i] = std::abs(residual[i]);
    const double sigma = 1.4826 * UpperMedian(abs_res);
    if (!(sigma > 0)) continue;  // exact fit: nothing for a robust loss to down-weight
    ceres::Problem::Options problem_options;
    problem_options.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
    ceres::Problem problem(problem_options);
    std::unique_ptr<ceres::LossFunction> loss;
    if (options.robust == RobustLoss::kHuber) loss = std::make_unique<ceres::HuberLoss>(1.345 * sigma);
    else loss = std::make_unique<ceres::CauchyLoss>(2.385 * sigma);
    for (Eigen::Index i = 0; i < psi.rows(); ++i)
      problem.AddResidualBlock(new LinearResidual(psi.row(i).data(), targets(i, d), r), loss.get(), w.data());
    ceres::Solver::Options solver;
    solver.linear_solver_type = ceres::DENSE_NORMAL_CHOLESKY;
    solver.max_num_iterations = options.robust_max_iterations;
    solver.num_threads = ThreadBudget();
    solver.logging_type = ceres::SILENT;
    ceres::Solver::Summary summary;
    ceres::Solve(solver, &problem, &summary);
    coefficients->col(d) = v * w;
  }
}

}  // namespace

PolynomialEncoder PolynomialEncoder::Fit(const Eigen::MatrixXd& inputs, const Eigen::MatrixXd& targets,
                                         const std::vector<bool>& wraps, const EncoderFitOptions& options,
                                         EncoderFitSummary* summary) {
  const auto start = std::chrono::steady_clock::now();
  if (const std::string why = options.Validate(); !why.empty()) throw ConfigError("encoder fit: " + why);
  if (inputs.rows() == 0) throw InputError("encoder fit: expected at least one training sample, got none");
  if (inputs.cols() != kNumInputs)
    throw InputError("encoder fit: expected 15 input columns (u), got " + std::to_string(inputs.cols()));
  if (targets.rows() != inputs.rows())
    throw InputError("encoder fit: " + std::to_string(inputs.rows()) + " inputs but " +
                     std::to_string(targets.rows()) + " target rows");
  if (static_cast<Eigen::Index>(wraps.size()) != targets.cols())
    throw InputError("encoder fit: wrap mask has " + std::to_string(wraps.size()) + " entries for " +
                     std::to_string(targets.cols()) + " DOFs");
  for (Eigen::Index i = 0; i < inputs.rows(); ++i)
    if (!inputs.row(i).allFinite() || !targets.row(i).allFinite())
      throw InputError("encoder fit: sample " + std::to_string(i) + ": expected finite inputs and targets, got NaN/inf");

  Eigen::MatrixXd y = targets;
  Eigen::VectorXd center = Eigen::VectorXd::Zero(targets.cols());
  for (Eigen::Index d = 0; d < y.cols(); ++d) {
    if (!wraps[d]) continue;
    center[d] = CircularMean(y.col(d));
    for (Eigen::Index i = 0; i < y.rows(); ++i) y(i, d) = UnwrapAround(y(i, d), center[d]);
  }
  LeastSquaresOptions ls_options;
  ls_options.ridge_lambda = options.ridge_lambda;
  ls_options.rcond = options.rcond;
  // The N x F design is only built where something needs it: the whole-design solve, the
  // robust refinement and the summary's residuals.
  Eigen::MatrixXd design;
  const auto need_design = [&]() -> const Eigen::MatrixXd& {
    if (design.size() == 0) design = DesignMatrix(options.encoding, inputs);
    return design;
  };
  LeastSquaresSolution ls;
  if (options.block_reduction && options.ridge_lambda == 0) {
    const auto reduced = detail::ReduceByContactBlocks(options.encoding, inputs, y);
    ls = SolveReducedLeastSquares(reduced.s, reduced.c, inputs.rows(), ls_options);
  } else {
    ls = SolveLeastSquares(need_design(), y, ls_options);
  }
  Eigen::MatrixXd c = ls.x;  // F x n_dof
  if (options.robust != RobustLoss::kNone) RobustRefine(need_design(), y, ls, options, &c);

  PolynomialEncoder encoder(options.encoding, c.transpose(), wraps, center);
  if (summary != nullptr) {
    summary->num_samples = static_cast<int>(inputs.rows());
    summary->num_features = NumFeatures(options.encoding);
    summary->numerical_rank = ls.rank;
    summary->condition_number = ls.condition_number;
    Eigen::MatrixXd residual = need_design() * c - y;
    for (Eigen::Index d = 0; d < y.cols(); ++d)
      if (wraps[d]) residual.col(d) = residual.col(d).unaryExpr([](double a) { return WrapAngleRad(a); });
    summary->train_rmse = (residual.colwise().squaredNorm() / static_cast<double>(y.rows())).cwiseSqrt().transpose();
    summary->fit_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  }
  return encoder;
}

void PolynomialEncoder::Evaluate(const Eigen::Ref<const Eigen::VectorXd>& u, Eigen::Ref<Eigen::VectorXd> dofs) const {
  if (encoding_ == Encoding::kQuadratic && u.size() == kNumInputs && dofs.size() == num_dofs()) {
    // The hot path of every estimate (120 calls per five-contact labelling): a dedicated
    // kernel, AVX2+FMA where the CPU has it (quadratic_kernel.hpp).
    EvaluateQuadratic(QuadraticKernel::kAuto, u.data(), coefficients_.data(), num_dofs(), dofs.data());
  } else {
    alignas(32) std::array<double, kMaxFeatures> buffer;
    Eigen::Map<Eigen::VectorXd> phi(buffer.data(), num_features());
    ExpandFeatures(encoding_, u, phi);
    dofs.noalias() = coefficients_ * phi;
  }
  for (int d : wrap_dofs_) dofs[d] = WrapAngleRad(dofs[d]);
}

Eigen::MatrixXd PolynomialEncoder::EvaluateBatch(const Eigen::MatrixXd& inputs) const {
  Eigen::MatrixXd out = DesignMatrix(encoding_, inputs) * coefficients_.transpose();
  for (int d : wrap_dofs_) out.col(d) = out.col(d).unaryExpr([](double a) { return WrapAngleRad(a); });
  return out;
}

}  // namespace handpose::estimation
