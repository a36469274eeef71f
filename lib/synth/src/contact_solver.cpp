#include "handpose/synth/contact_solver.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include <Eigen/Cholesky>

#include "handpose/core/error.hpp"
#include "handpose/core/units.hpp"
#include "handpose/kinematics/forward_kinematics.hpp"

namespace handpose::synth {

using kinematics::kNumFingers;

// Sequential quadratic programming with an active set: each iteration linearises the
// fingertip and joint positions and solves
//   min 1/2 |q + dq - prior|^2_P  s.t.  equality goals, active clearances, bounds
// in closed form (P = diag(1 / sd^2)). Goals are hard constraints, so contact tips land
// on the plane to solver precision; a penalty formulation (Ceres, stiff hinges, bounds)
// thrashed for dozens of iterations per frame (docs/synth-estimation.md).
struct ContactSolver::Impl {
  struct Row {
    Eigen::RowVectorXd a;  // d(value)/dq
    double value = 0.0;    // equality: want 0; inequality: want >= 0
    bool inequality = false;
  };

  const kinematics::HandModel& model;
  ContactSolverSettings settings;
  kinematics::HandModelData data;
  Eigen::VectorXd inv_var;  // 1 / sd^2
  std::vector<int> clearance_joints;
  Eigen::Matrix<double, 3 * kNumFingers, Eigen::Dynamic> tip_jacobian;
  Eigen::Matrix3Xd point_jacobian;
  std::vector<Row> rows;  // the goal rows at the q of the last BuildRows

  Impl(const kinematics::HandModel& m, ContactSolverSettings s) : model(m), settings(s), data(m) {}

  // Builds the goal rows at q; with `need_jacobian` false only the values.
  void BuildRows(const TipTargets& targets, const Eigen::VectorXd& q, bool need_jacobian) {
    const int n = model.num_dofs();
    rows.clear();
    kinematics::ForwardKinematics(model, q, &data);
    if (need_jacobian) kinematics::FingertipJacobian(model, data, &tip_jacobian);
    auto add = [&](double value, bool inequality, int jrow) {
      Row r;
      r.value = value;
      r.inequality = inequality;
      if (need_jacobian) r.a = tip_jacobian.row(jrow);
      rows.push_back(std::move(r));
    };
    for (int f = 0; f < kNumFingers; ++f) {
      const Eigen::Vector3d tip = data.fingertip_world.row(f).transpose();
      const Eigen::Vector3d& t = targets.target_cm[f];
      switch (targets.goal[f]) {
        case TipGoal::kContact:
          add(tip.x() - t.x(), false, 3 * f);
          add(tip.y() - t.y(), false, 3 * f + 1);
          add(tip.z(), false, 3 * f + 2);
          break;
        case TipGoal::kContactZ: add(tip.z(), false, 3 * f + 2); break;
        case TipGoal::kHeight: add(tip.z() + t.z(), false, 3 * f + 2); break;  // height = -z
        case TipGoal::kFree: {
          // height - clearance >= 0, i.e. -z - c >= 0; the row is d(-z)/dq.
          add(-tip.z() - settings.clearance_cm, true, 3 * f + 2);
          if (need_jacobian) rows.back().a = -rows.back().a;
          break;
        }
      }
    }
    for (int j : clearance_joints) {
      const Eigen::Vector3d p = data.joint_world[static_cast<std::size_t>(j)].translation();
      Row r;
      r.value = -p.z() - settings.joint_clearance_cm;
      r.inequality = true;
      if (need_jacobian) {
        point_jacobian.setZero(3, n);
        kinematics::PointJacobian(model, data, j, p, point_jacobian);
        r.a = -point_jacobian.row(2);
      }
      rows.push_back(std::move(r));
    }
  }

  // The worst goal violation of the current rows (cm).
  double Violation() const {
    double v = 0.0;
    for (const Row& r : rows) v = std::max(v, r.inequality ? -r.value : std::abs(r.value));
    return v;
  }

  // l1 merit at q: prior cost plus the heavily weighted goal violation. Rebuilds the rows.
  double Merit(const TipTargets& targets, const Eigen::VectorXd& prior, const Eigen::VectorXd& q) {
    const int n = model.num_dofs();
    const std::vector<bool>& wraps = model.wrap_mask();
    BuildRows(targets, q, false);
    double cost = 0.0;
    for (int i = 0; i < n; ++i) {
      const double d = wraps[i] ? WrapAngleRad(q[i] - prior[i]) : q[i] - prior[i];
      cost += 0.5 * inv_var[i] * d * d;
    }
    double v = 0.0;
    for (const Row& r : rows) v += r.inequality ? std::max(0.0, -r.value) : std::abs(r.value);
    return cost + 1e5 * v;
  }

  // The QP step dq at q (rows built with their Jacobians; `d` = q - prior, wrapped): an
  // active set over the inequalities and the joint bounds.
  Eigen::VectorXd ActiveSetStep(const Eigen::VectorXd& q, const Eigen::VectorXd& d) const {
    const int n = model.num_dofs();
    const Eigen::VectorXd& lo = model.lower_limits();
    const Eigen::VectorXd& hi = model.upper_limits();
    const std::vector<bool>& wraps = model.wrap_mask();
    const int num_rows = static_cast<int>(rows.size());
    // Working set: every equality, inequalities that are violated or nearly active.
    std::vector<bool> in(static_cast<std::size_t>(num_rows));
    for (int r = 0; r < num_rows; ++r) in[r] = !rows[r].inequality || rows[r].value <= 1e-6;
    std::vector<int> fixed(static_cast<std::size_t>(n), 0);  // -1 at lower, +1 at upper bound
    Eigen::VectorXd dq = Eigen::VectorXd::Zero(n);
    for (int pass = 0; pass < 4 * n; ++pass) {
      std::vector<int> active;
      for (int r = 0; r < num_rows; ++r)
        if (in[r]) active.push_back(r);
      // Fixed variables move exactly to their bound.
      Eigen::VectorXd dfix = Eigen::VectorXd::Zero(n);
      for (int i = 0; i < n; ++i)
        if (fixed[i] != 0) dfix[i] = (fixed[i] < 0 ? lo[i] : hi[i]) - q[i];
      const int num_active = static_cast<int>(active.size());
      Eigen::MatrixXd a(num_active, n);
      Eigen::VectorXd b(num_active);
      for (int k = 0; k < num_active; ++k) {
        a.row(k) = rows[active[k]].a;
        b[k] = -rows[active[k]].value;
      }
      // Free variables: dq_f = -d_f + P_f^-1 A_f^T lambda, with A dq = b.
      Eigen::VectorXd pinv = inv_var.cwiseInverse();
      for (int i = 0; i < n; ++i)
        if (fixed[i] != 0) pinv[i] = 0.0;
      Eigen::VectorXd base = -d;
      for (int i = 0; i < n; ++i)
        if (fixed[i] != 0) base[i] = dfix[i];
      Eigen::VectorXd lambda = Eigen::VectorXd::Zero(num_active);
      if (num_active > 0) {
        Eigen::MatrixXd s = a * pinv.asDiagonal() * a.transpose();
        s.diagonal().array() += 1e-12 * (1.0 + s.diagonal().maxCoeff());
        lambda = s.ldlt().solve(b - a * base);
      }
      dq = base + pinv.asDiagonal() * (a.transpose() * lambda);
      // Constraints that the step would break join; clearances that pull the wrong
      // way (negative multiplier) leave; variables that cross a bound are fixed.
      int worst_row = -1;
      double worst = -1e-9;
      for (int r = 0; r < num_rows; ++r) {
        if (in[r] || !rows[r].inequality) continue;
        const double predicted = rows[r].value + rows[r].a.dot(dq);
        if (predicted < worst) {
          worst = predicted;
          worst_row = r;
        }
      }
      int worst_var = -1;
      double worst_excess = 1e-12;
      for (int i = 0; i < n; ++i) {
        if (fixed[i] != 0 || wraps[i]) continue;
        const double excess = std::max(lo[i] - (q[i] + dq[i]), (q[i] + dq[i]) - hi[i]);
        if (excess > worst_excess) {
          worst_excess = excess;
          worst_var = i;
        }
      }
      if (worst_var >= 0) {
        fixed[worst_var] = q[worst_var] + dq[worst_var] < lo[worst_var] ? -1 : 1;
        continue;
      }
      if (worst_row >= 0) {
        in[worst_row] = true;
        continue;
      }
      int drop = -1;
      double most_negative = -1e-12;
      for (int k = 0; k < num_active; ++k) {
        if (rows[active[k]].inequality && lambda[k] < most_negative && rows[active[k]].value > -1e-9) {
          most_negative = lambda[k];
          drop = active[k];
        }
      }
      if (drop >= 0) {
        in[drop] = false;
        continue;
      }
      // Bound multipliers: release a fixed variable the prior pulls back inside.
      int release = -1;
      for (int i = 0; i < n && release < 0; ++i) {
        if (fixed[i] == 0) continue;
        const double g = inv_var[i] * (d[i] + dq[i]) - a.col(i).dot(lambda);  // gradient of the QP
        if ((fixed[i] < 0 && g < 0.0) || (fixed[i] > 0 && g > 0.0)) release = i;
      }
      if (release >= 0) {
        fixed[release] = 0;
        continue;
      }
      break;
    }
    return dq;
  }

  // Long steps through a strongly curved chain overshoot: cap them, then backtrack on the
  // merit. Returns the accepted point (the last tried when none improves).
  Eigen::VectorXd LineSearch(const TipTargets& targets, const Eigen::VectorXd& prior, const Eigen::VectorXd& q,
                             const Eigen::VectorXd& dq) {
    const int n = model.num_dofs();
    const std::vector<bool>& angular = model.angular_mask();
    double scale = 1.0;
    for (int i = 0; i < n; ++i) {
      const double cap = angular[i] ? 0.35 : 3.0;
      if (std::abs(dq[i]) * scale > cap) scale = cap / std::abs(dq[i]);
    }
    const double merit0 = Merit(targets, prior, q);
    Eigen::VectorXd trial = q;
    double step = scale;
    for (int k = 0; k < 12; ++k, step *= 0.5) {
      trial = q + step * dq;
      model.ClampToLimits(trial);
      if (Merit(targets, prior, trial) < merit0) break;
    }
    return trial;
  }

  // SQP iterations from *q until the goals hold and q stops moving; returns their number.
  int Iterate(const TipTargets& targets, const Eigen::VectorXd& prior, Eigen::VectorXd* q_io) {
    Eigen::VectorXd& q = *q_io;
    const int n = model.num_dofs();
    const std::vector<bool>& wraps = model.wrap_mask();
    constexpr double kTolCm = 1e-6;
    int iterations = 0;
    for (int it = 0; it < settings.max_iterations; ++it) {
      BuildRows(targets, q, true);
      Eigen::VectorXd d = q - prior;
      for (int i = 0; i < n; ++i)
        if (wraps[i]) d[i] = WrapAngleRad(d[i]);
      const Eigen::VectorXd dq = ActiveSetStep(q, d);
      const Eigen::VectorXd trial = LineSearch(targets, prior, q, dq);
      const double moved = (trial - q).cwiseAbs().maxCoeff();
      q = trial;
      iterations = it + 1;
      BuildRows(targets, q, false);
      if (Violation() < kTolCm && moved < 1e-6) break;
      if (moved < 1e-12) break;
    }
    return iterations;
  }

  // The goals' residuals at q, into `report`.
  void MeasureGoals(const TipTargets& targets, const Eigen::VectorXd& q, SolveReport* report) {
    kinematics::ForwardKinematics(model, q, &data);
    report->min_free_height_cm = std::numeric_limits<double>::infinity();
    for (int f = 0; f < kNumFingers; ++f) {
      const Eigen::Vector3d tip = data.fingertip_world.row(f).transpose();
      const Eigen::Vector3d& t = targets.target_cm[f];
      switch (targets.goal[f]) {
        case TipGoal::kFree: report->min_free_height_cm = std::min(report->min_free_height_cm, -tip.z()); break;
        case TipGoal::kHeight:
          report->max_contact_error_cm = std::max(report->max_contact_error_cm, std::abs(-tip.z() - t.z()));
          break;
        case TipGoal::kContactZ: report->max_contact_error_cm = std::max(report->max_contact_error_cm, std::abs(tip.z())); break;
        case TipGoal::kContact:
          report->max_contact_error_cm = std::max(
              report->max_contact_error_cm, Eigen::Vector3d(tip.x() - t.x(), tip.y() - t.y(), tip.z()).norm());
          break;
      }
    }
  }
};

ContactSolver::ContactSolver(const kinematics::HandModel& model, const Eigen::VectorXd& prior_sd,
                             ContactSolverSettings settings)
    : impl_(std::make_unique<Impl>(model, settings)) {
  model.CheckSize("ContactSolver prior_sd", prior_sd.size());
  if (!(prior_sd.array() > 0.0).all() || !prior_sd.allFinite()) {
    throw ConfigError("ContactSolver: every prior sd must be finite and > 0");
  }
  impl_->inv_var = prior_sd.array().square().inverse().matrix();
  for (int j = 0; j < model.num_joints(); ++j) {
    if (model.joints()[j].parent >= 0) impl_->clearance_joints.push_back(j);
  }
}

ContactSolver::~ContactSolver() = default;

SolveReport ContactSolver::Solve(const Eigen::VectorXd& prior_in, const TipTargets& targets, Eigen::VectorXd* q_io) {
  Impl& solver = *impl_;
  const kinematics::HandModel& model = solver.model;
  model.CheckSize("ContactSolver::Solve prior", prior_in.size());
  model.CheckSize("ContactSolver::Solve q", q_io->size());
  Eigen::VectorXd prior = prior_in;
  model.ClampToLimits(prior);
  SolveReport report;

  // Hovering: when the prior meets every goal it is the optimum.
  solver.BuildRows(targets, prior, false);
  const bool all_free =
      std::all_of(targets.goal.begin(), targets.goal.end(), [](TipGoal g) { return g == TipGoal::kFree; });
  Eigen::VectorXd q;
  if (all_free && solver.Violation() <= 0.0) {
    q = prior;
    report.shortcut = true;
  } else {
    q = *q_io;
    model.ClampToLimits(q);
    report.iterations = solver.Iterate(targets, prior, &q);
  }

  *q_io = q;
  solver.MeasureGoals(targets, q, &report);
  return report;
}

}  // namespace handpose::synth
