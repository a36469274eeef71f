#include "handpose/sync/trajectory.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>

#include <Eigen/Cholesky>
#include <Eigen/LU>
#include <fmt/format.h>

namespace handpose::sync {
namespace {

Eigen::Vector2d At(const FingertipPaths& p, Eigen::Index i, int f) { return p.uv_cm.row(i).segment<2>(2 * f).transpose(); }
bool Known(const FingertipPaths& p, Eigen::Index i, int f) {
  return i >= 0 && i < p.uv_cm.rows() && std::isfinite(p.uv_cm(i, 2 * f)) && std::isfinite(p.uv_cm(i, 2 * f + 1));
}

// The fit's parameters: offset (s), drift (ppm), rotation (rad), then one 2-D translation
// per finger group (all fingers share one without per-finger offsets), then three
// segment-frame offsets per finger with samples.
struct ParameterLayout {
  std::array<int, 5> count{};        // labelled samples per finger
  std::array<int, 5> group{};        // translation group per finger (-1: no samples)
  int groups = 0;
  std::array<int, 5> segment_col{};  // first segment-offset column per finger (-1: none)
  int num_params = 0;
  int TranslationCol(int finger) const { return 3 + 2 * group[static_cast<std::size_t>(finger)]; }
};

ParameterLayout LayOutParameters(const FingertipPaths& paths, const std::vector<TrajectorySample>& samples,
                                 const TrajectoryFitOptions& o) {
  ParameterLayout layout;
  for (const auto& s : samples)
    if (s.finger >= 0 && s.finger < 5) ++layout.count[static_cast<std::size_t>(s.finger)];
  for (int f = 0; f < 5; ++f) {
    layout.group[static_cast<std::size_t>(f)] = -1;
    if (layout.count[static_cast<std::size_t>(f)] == 0) continue;
    layout.group[static_cast<std::size_t>(f)] = o.per_finger_offsets ? layout.groups++ : 0;
    if (!o.per_finger_offsets) layout.groups = 1;
  }
  const bool segment_offsets =
      o.segment_offsets && paths.segment_rows.rows() == paths.uv_cm.rows() && paths.segment_rows.cols() == 30;
  layout.num_params = 3 + 2 * layout.groups;
  for (int f = 0; f < 5; ++f) {
    layout.segment_col[static_cast<std::size_t>(f)] = -1;
    if (segment_offsets && layout.count[static_cast<std::size_t>(f)] > 0)
      layout.segment_col[static_cast<std::size_t>(f)] = layout.num_params, layout.num_params += 3;
  }
  return layout;
}

// Segment rows of finger f at mocap time t, linearly interpolated (they turn slowly).
bool SegmentRowsAt(const FingertipPaths& paths, int f, double t, Eigen::Matrix<double, 2, 3>* l) {
  const double x = t * paths.rate_hz;
  const Eigen::Index n = paths.segment_rows.rows();
  const Eigen::Index i = std::clamp<Eigen::Index>(static_cast<Eigen::Index>(std::floor(x)), 0, n - 2);
  const double w = x - static_cast<double>(i);
  const auto a = paths.segment_rows.row(i).segment<6>(6 * f), b = paths.segment_rows.row(i + 1).segment<6>(6 * f);
  if (!a.allFinite() || !b.allFinite()) return false;
  const Eigen::Matrix<double, 1, 6> m = (1 - w) * a + w * b;
  *l << m[0], m[1], m[2], m[3], m[4], m[5];
  return true;
}

// One touch sample at the current parameters.
struct SampleResidual {
  bool ok = false;
  Eigen::Vector2d residual;  // cm
  Eigen::Vector2d velocity;  // the path's (cm/s), taken once at the starting clock
  Eigen::Matrix<double, 2, 3> segment_rows = Eigen::Matrix<double, 2, 3>::Zero();  // at tau
};

// The touch samples' residuals against the fingertip paths, and the normal equations of the
// Huber-weighted problem with the drift and segment-offset priors.
struct TrajectoryProblem {
  TrajectoryProblem(const FingertipPaths& paths_in, const std::vector<TrajectorySample>& samples_in,
                    const TrajectoryFitOptions& options_in, const ParameterLayout& layout_in, double prior_drift_in)
      : paths(paths_in),
        samples(samples_in),
        o(options_in),
        layout(layout_in),
        prior_drift(prior_drift_in),
        residuals(samples_in.size()),
        excluded(samples_in.size(), 0),
        have_velocity(samples_in.size(), 0),
        h(layout_in.num_params, layout_in.num_params),
        g(layout_in.num_params) {}

  void Evaluate(const Eigen::VectorXd& q);
  double RobustSigma() const;
  // sigma and the drift prior's weight from the current residuals.
  void UpdateScale() {
    sigma = RobustSigma();
    drift_prior_weight = o.drift_prior_ppm > 0 ? sigma * sigma / (o.drift_prior_ppm * o.drift_prior_ppm) : 0.0;
  }
  double Weight(const SampleResidual& e) const {
    const double a = e.residual.norm(), k = o.huber_k * sigma;
    return a <= k ? 1.0 : k / a;
  }
  void Assemble(const Eigen::VectorXd& q);

  const FingertipPaths& paths;
  const std::vector<TrajectorySample>& samples;
  const TrajectoryFitOptions& o;
  const ParameterLayout& layout;
  const double prior_drift;  // ppm, the drift prior's mean
  std::vector<SampleResidual> residuals;
  std::vector<char> excluded, have_velocity;
  Eigen::MatrixXd h;  // normal equations h step = -g
  Eigen::VectorXd g;
  double sigma = 0.0, drift_prior_weight = 0.0;
};

void TrajectoryProblem::Evaluate(const Eigen::VectorXd& q) {
  const double c = std::cos(q[2]), s = std::sin(q[2]);
  Eigen::Matrix2d rot;
  rot << c, -s, s, c;
  for (std::size_t k = 0; k < samples.size(); ++k) {
    const auto& smp = samples[k];
    SampleResidual& e = residuals[k];
    e.ok = false;
    if (smp.finger < 0 || smp.finger > 4 || excluded[k]) continue;
    const double tau = q[0] + (1.0 + q[1] * 1e-6) * smp.touch_time_s;
    Eigen::Vector2d pos;
    if (!InterpolatePath(paths, smp.finger, tau, &pos, nullptr)) continue;
    // The velocity (the Jacobian's instrument) is taken once, at the starting clock:
    // the clock moves by far less than its 150 ms span, and a fixed instrument keeps
    // the iterations cheap and the fixed point unchanged.
    if (!have_velocity[k]) {
      if (!PathChordVelocity(paths, smp.finger, tau, o.velocity_reach_frames, &e.velocity)) {
        excluded[k] = 1;
        continue;
      }
      have_velocity[k] = 1;
    }
    e.residual = rot * smp.xy_cm + q.segment<2>(layout.TranslationCol(smp.finger)) - pos;
    const int sc = layout.segment_col[static_cast<std::size_t>(smp.finger)];
    if (sc >= 0) {
      if (!SegmentRowsAt(paths, smp.finger, tau, &e.segment_rows)) continue;
      e.residual -= e.segment_rows * q.segment<3>(sc);
    }
    e.ok = true;
  }
}

double TrajectoryProblem::RobustSigma() const {
  std::vector<double> d;
  for (const auto& e : residuals)
    if (e.ok) d.push_back(e.residual.norm());
  if (d.empty()) return 0.0;
  const auto mid = d.begin() + static_cast<std::ptrdiff_t>(d.size() / 2);
  std::nth_element(d.begin(), mid, d.end());
  return *mid / 1.1774;  // median of a 2-D Gaussian's radius = sqrt(2 ln 2) sigma
}

// Normal equations of the weighted problem at the current evaluation.
void TrajectoryProblem::Assemble(const Eigen::VectorXd& q) {
  const double c = std::cos(q[2]), s = std::sin(q[2]);
  Eigen::Matrix2d drot;
  drot << -s, -c, c, -s;
  h.setZero();
  g.setZero();
  // A sample's Jacobian has at most 8 non-zero columns (clock 2, rotation, its finger's
  // translation 2 and segment offset 3): accumulate the compact block, not np x np.
  Eigen::Matrix<double, 2, 8> j;
  std::array<int, 8> idx{};
  for (std::size_t k = 0; k < samples.size(); ++k) {
    const SampleResidual& e = residuals[k];
    if (!e.ok) continue;
    j.setZero();
    j.col(0) = -e.velocity;
    j.col(1) = -e.velocity * 1e-6 * samples[k].touch_time_s;
    j.col(2) = drot * samples[k].xy_cm;
    const int col = layout.TranslationCol(samples[k].finger);
    j(0, 3) = 1.0;
    j(1, 4) = 1.0;
    idx = {0, 1, 2, col, col + 1, -1, -1, -1};
    int m = 5;
    if (const int sc = layout.segment_col[static_cast<std::size_t>(samples[k].finger)]; sc >= 0) {
      j.middleCols<3>(5) = -e.segment_rows;
      idx[5] = sc, idx[6] = sc + 1, idx[7] = sc + 2;
      m = 8;
    }
    const double w = Weight(e);
    const Eigen::Matrix<double, 8, 8> jtj = w * j.transpose() * j;
    const Eigen::Matrix<double, 8, 1> jtr = w * j.transpose() * e.residual;
    for (int a = 0; a < m; ++a) {
      g[idx[static_cast<std::size_t>(a)]] += jtr[a];
      for (int b = 0; b < m; ++b) h(idx[static_cast<std::size_t>(a)], idx[static_cast<std::size_t>(b)]) += jtj(a, b);
    }
  }
  if (o.fit_drift && o.drift_prior_ppm > 0) {
    h(1, 1) += drift_prior_weight;
    g[1] += drift_prior_weight * (q[1] - prior_drift);
  }
  if (o.segment_offset_prior_cm > 0) {
    const double ls = sigma * sigma / (o.segment_offset_prior_cm * o.segment_offset_prior_cm);
    for (int f = 0; f < 5; ++f) {
      const int sc = layout.segment_col[static_cast<std::size_t>(f)];
      if (sc < 0) continue;
      for (int a = 0; a < 3; ++a) h(sc + a, sc + a) += ls, g[sc + a] += ls * q[sc + a];
    }
  }
  if (!o.fit_drift) {  // drift held at drift0: decouple its row and column
    h.row(1).setZero();
    h.col(1).setZero();
    h(1, 1) = 1.0;
    g[1] = 0.0;
  }
}

// Residuals at the starting parameters; samples whose fingertip moves faster than
// max_speed_cm_s left out. False (with the reason) when too few samples move.
bool SelectSamples(TrajectoryProblem& problem, const Eigen::VectorXd& p, TrajectoryFit* fit) {
  const TrajectoryFitOptions& o = problem.o;
  std::vector<SampleResidual>& residuals = problem.residuals;
  problem.Evaluate(p);
  for (std::size_t k = 0; k < residuals.size(); ++k)
    if (residuals[k].ok && residuals[k].velocity.norm() > o.max_speed_cm_s) problem.excluded[k] = 1, residuals[k].ok = false;
  int moving = 0, used = 0;
  for (std::size_t k = 0; k < residuals.size(); ++k) {
    if (!residuals[k].ok) continue;
    ++used;
    moving += residuals[k].velocity.norm() >= o.moving_speed_cm_s;
  }
  fit->used_samples = used;
  fit->moving_samples = moving;
  if (moving < o.min_moving_samples) {
    fit->reason = fmt::format("{} moving touch samples (fingertip faster than {} cm/s), need {}", moving,
                              o.moving_speed_cm_s, o.min_moving_samples);
    return false;
  }
  return true;
}

// Gauss-Newton steps on the Huber-weighted problem; false (with the reason) when it fails.
bool IterateGaussNewton(TrajectoryProblem& problem, Eigen::VectorXd* p, TrajectoryFit* fit) {
  for (int it = 0; it < problem.o.max_iterations; ++it) {
    problem.UpdateScale();
    if (!(problem.sigma > 0)) {
      fit->reason = "zero residuals";
      return false;
    }
    problem.Assemble(*p);
    const Eigen::LDLT<Eigen::MatrixXd> ldlt(problem.h);
    if (ldlt.info() != Eigen::Success || !ldlt.isPositive()) {
      fit->reason = "singular normal equations";
      return false;
    }
    const Eigen::VectorXd step = -ldlt.solve(problem.g);
    if (!step.allFinite()) {
      fit->reason = "singular normal equations";
      return false;
    }
    *p += step;
    problem.Evaluate(*p);
    fit->iterations = it + 1;
    if (std::abs(step[0]) < 1e-7 && std::abs(step[1]) < 1e-3 && std::abs(step[2]) < 1e-7) break;
  }
  return true;
}

// The parameters' covariance at the solution and the clock's variance at the reference time.
struct ClockCovariance {
  Eigen::MatrixXd cov;
  double t_ref = 0.0;    // the timing-information-weighted mean touch time
  double var_ref = 0.0;  // of the clock at t_ref
  int clusters = 0, inliers = 0;
  std::vector<std::size_t> order;  // sample indices by touch time
};

// Standard errors at the solution: the larger of the model-based s^2 H^-1 and a
// cluster-robust sandwich. Consecutive samples share the slowly varying tracking
// error (and the fingers of one hand share the root's), so clusters are blocks of
// consecutive samples (a new one after cluster_block_s or a pause of cluster_gap_s).
ClockCovariance EstimateCovariance(TrajectoryProblem& problem, const Eigen::VectorXd& p) {
  const TrajectoryFitOptions& o = problem.o;
  const std::vector<TrajectorySample>& samples = problem.samples;
  const int np = problem.layout.num_params;
  problem.UpdateScale();
  problem.Assemble(p);
  const Eigen::MatrixXd bread = problem.h.inverse();
  ClockCovariance out;
  std::vector<std::size_t>& order = out.order;
  order.resize(samples.size());
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(),
            [&](std::size_t a, std::size_t b) { return samples[a].touch_time_s < samples[b].touch_time_s; });
  const double cs = std::cos(p[2]), sn = std::sin(p[2]);
  Eigen::Matrix2d drot;
  drot << -sn, -cs, cs, -sn;
  Eigen::MatrixXd meat = Eigen::MatrixXd::Zero(np, np);
  Eigen::VectorXd cluster_score = Eigen::VectorXd::Zero(np);
  double ss = 0, wsum = 0, info = 0, info_t = 0;
  int clusters = 0, inliers = 0, in_cluster = 0;
  double block_start = 0, last = -1e300;
  Eigen::Matrix<double, 2, Eigen::Dynamic> j(2, np);
  for (std::size_t idx : order) {
    const SampleResidual& e = problem.residuals[idx];
    if (!e.ok) continue;
    const double t = samples[idx].touch_time_s;
    if (in_cluster > 0 && (t - block_start > o.cluster_block_s || t - last > o.cluster_gap_s)) {
      meat.noalias() += cluster_score * cluster_score.transpose();
      cluster_score.setZero();
      ++clusters;
      in_cluster = 0;
    }
    if (in_cluster == 0) block_start = t;
    last = t;
    ++in_cluster;
    j.setZero();
    j.col(0) = -e.velocity;
    j.col(1) = -e.velocity * 1e-6 * t;
    j.col(2) = drot * samples[idx].xy_cm;
    const int col = problem.layout.TranslationCol(samples[idx].finger);
    j(0, col) = 1.0;
    j(1, col + 1) = 1.0;
    if (const int sc = problem.layout.segment_col[static_cast<std::size_t>(samples[idx].finger)]; sc >= 0)
      j.middleCols<3>(sc) = -e.segment_rows;
    const double w = problem.Weight(e);
    info += w * e.velocity.squaredNorm();  // the sample's timing information (up to 1/sigma^2)
    info_t += w * e.velocity.squaredNorm() * t;
    cluster_score.noalias() += w * j.transpose() * e.residual;
    ss += w * e.residual.squaredNorm();
    wsum += 1.0;
    inliers += w >= 1.0;
  }
  if (in_cluster > 0) {
    meat.noalias() += cluster_score * cluster_score.transpose();
    ++clusters;
  }
  const double dof = std::max(1.0, 2.0 * wsum - np);
  out.cov = ss / dof * bread;
  // The clock at the reference time is a linear combination of offset and drift: its
  // variance from each covariance, the larger one kept (as for the diagonal).
  out.t_ref = info > 0 ? info_t / info : 0.0;
  Eigen::VectorXd e_ref = Eigen::VectorXd::Zero(np);
  e_ref[0] = 1.0;
  e_ref[1] = o.fit_drift ? 1e-6 * out.t_ref : 0.0;  // a held drift has no error
  out.var_ref = e_ref.dot(out.cov * e_ref);
  if (clusters > np) {
    // CR1 small-sample factor G/(G-1) (N-1)/(N-K) (Cameron & Miller 2015). The earlier
    // G/(G-K) inflated the variance 3x at 41 clusters and 28 parameters although most of
    // them (finger translations, segment offsets) are local to one finger's samples: the
    // reported SE was ~1.8x the Cramer-Rao bound and the error spread on the training sessions.
    const double g = clusters, nobs = 2.0 * wsum;
    const double cr1 = g / (g - 1.0) * (nobs - 1.0) / std::max(1.0, nobs - np);
    const Eigen::MatrixXd robust = cr1 * bread * meat * bread;
    out.var_ref = std::max(out.var_ref, e_ref.dot(robust * e_ref));
    for (int a = 0; a < np; ++a) out.cov(a, a) = std::max(out.cov(a, a), robust(a, a));
  }
  out.clusters = clusters;
  out.inliers = inliers;
  return out;
}

// The solution, its standard errors and the per-finger translations and offsets into the fit.
void WriteSolution(const TrajectoryProblem& problem, const Eigen::VectorXd& p, const ClockCovariance& c,
                   TrajectoryFit* fit) {
  const ParameterLayout& layout = problem.layout;
  fit->clusters = c.clusters;
  fit->inliers = c.inliers;
  fit->robust_sigma_mm = problem.sigma * 10.0;
  fit->offset_s = p[0];
  fit->drift_ppm = p[1];
  fit->offset_se_s = std::sqrt(std::max(0.0, c.cov(0, 0)));
  fit->drift_se_ppm = problem.o.fit_drift ? std::sqrt(std::max(0.0, c.cov(1, 1))) : 0.0;
  fit->reference_touch_time_s = c.t_ref;
  fit->reference_offset_s = p[0] + p[1] * 1e-6 * c.t_ref;
  fit->reference_offset_se_s = std::sqrt(std::max(0.0, c.var_ref));
  fit->rotation_rad = p[2];
  Eigen::Vector2d mean = Eigen::Vector2d::Zero();
  int total = 0;
  for (int f = 0; f < 5; ++f) {
    const auto fi = static_cast<std::size_t>(f);
    fit->finger_samples[fi] = layout.count[fi];
    if (layout.group[fi] < 0) continue;
    mean += layout.count[fi] * p.segment<2>(layout.TranslationCol(f));
    total += layout.count[fi];
  }
  fit->translation_cm = mean / std::max(1, total);
  for (int f = 0; f < 5; ++f)
    if (layout.segment_col[static_cast<std::size_t>(f)] >= 0)
      fit->segment_offset_cm[static_cast<std::size_t>(f)] = p.segment<3>(layout.segment_col[static_cast<std::size_t>(f)]);
  for (int f = 0; f < 5; ++f)
    fit->finger_offset_cm[static_cast<std::size_t>(f)] =
        layout.group[static_cast<std::size_t>(f)] < 0
            ? Eigen::Vector2d::Zero()
            : Eigen::Vector2d(p.segment<2>(layout.TranslationCol(f)) - fit->translation_cm);
}

// Whether the solution is usable: finite, with enough error clusters, and moving the clock
// mid-log by at most max_change_s (else the reason).
bool AcceptSolution(const std::vector<TrajectorySample>& samples, const Eigen::VectorXd& p, const ClockCovariance& c,
                    double offset0_s, double drift0_ppm, const TrajectoryFitOptions& o, TrajectoryFit* fit) {
  if (!p.allFinite() || !std::isfinite(fit->offset_se_s)) {
    fit->reason = "no finite solution";
    return false;
  }
  if (c.clusters < o.min_clusters) {
    fit->reason = fmt::format("{} error clusters of moving contacts, need {}", c.clusters, o.min_clusters);
    return false;
  }
  double t_mid = 0;
  if (!c.order.empty()) t_mid = (samples[c.order.front()].touch_time_s + samples[c.order.back()].touch_time_s) / 2;
  const double change = (p[0] + p[1] * 1e-6 * t_mid) - (offset0_s + drift0_ppm * 1e-6 * t_mid);
  if (std::abs(change) > o.max_change_s) {
    fit->reason = fmt::format("moved the clock by {:+.1f} ms mid-log (more than {:.0f} ms)", change * 1e3, o.max_change_s * 1e3);
    return false;
  }
  return true;
}

}  // namespace

bool InterpolatePath(const FingertipPaths& p, int f, double t_s, Eigen::Vector2d* pos, Eigen::Vector2d* vel) {
  const double x = t_s * p.rate_hz;
  const Eigen::Index n = p.uv_cm.rows();
  if (!(x >= 0.0) || x > static_cast<double>(n - 1) || n < 2) return false;
  Eigen::Index i = std::min<Eigen::Index>(static_cast<Eigen::Index>(std::floor(x)), n - 2);
  if (!Known(p, i, f) || !Known(p, i + 1, f)) return false;
  const double u = x - static_cast<double>(i);
  const Eigen::Vector2d p0 = At(p, i, f), p1 = At(p, i + 1, f);
  // Tangents per frame step: central differences where both neighbours are known,
  // else the chord (so a gap next to the interval degrades to a one-sided estimate).
  const Eigen::Vector2d m0 = Known(p, i - 1, f) ? Eigen::Vector2d((p1 - At(p, i - 1, f)) / 2) : Eigen::Vector2d(p1 - p0);
  const Eigen::Vector2d m1 = Known(p, i + 2, f) ? Eigen::Vector2d((At(p, i + 2, f) - p0) / 2) : Eigen::Vector2d(p1 - p0);
  const double u2 = u * u, u3 = u2 * u;
  *pos = (2 * u3 - 3 * u2 + 1) * p0 + (u3 - 2 * u2 + u) * m0 + (-2 * u3 + 3 * u2) * p1 + (u3 - u2) * m1;
  if (vel != nullptr)
    *vel = p.rate_hz * ((6 * u2 - 6 * u) * p0 + (3 * u2 - 4 * u + 1) * m0 + (-6 * u2 + 6 * u) * p1 + (3 * u2 - 2 * u) * m1);
  return true;
}

bool PathChordVelocity(const FingertipPaths& p, int f, double t_s, int reach, Eigen::Vector2d* vel) {
  const double x = t_s * p.rate_hz;
  const Eigen::Index n = p.uv_cm.rows();
  if (!(x >= 0.0) || x > static_cast<double>(n - 1) || n < 2) return false;
  const Eigen::Index i = std::min<Eigen::Index>(static_cast<Eigen::Index>(std::floor(x)), n - 2);
  reach = std::max(reach, 2);
  // Least-squares slope over frames i-reach..i-2 and i+3..i+1+reach (the interpolation's
  // frames i-1..i+2 left out), time measured from the interval's middle i + 1/2.
  double sw = 0, st = 0, stt = 0;
  Eigen::Vector2d sp = Eigen::Vector2d::Zero(), stp = Eigen::Vector2d::Zero();
  int before = 0, after = 0;
  for (Eigen::Index k = i - reach; k <= i + 1 + reach; ++k) {
    if ((k >= i - 1 && k <= i + 2) || !Known(p, k, f)) continue;
    const double t = static_cast<double>(k) - (static_cast<double>(i) + 0.5);
    const Eigen::Vector2d q = At(p, k, f);
    sw += 1, st += t, stt += t * t, sp += q, stp += t * q;
    (k < i ? before : after) += 1;
  }
  if (before < 1 || after < 1) return false;
  const double den = sw * stt - st * st;
  if (!(den > 0)) return false;
  *vel = (sw * stp - st * sp) / den * p.rate_hz;
  return true;
}

TrajectoryFit FitClockToTrajectories(const FingertipPaths& paths, const std::vector<TrajectorySample>& samples,
                                     double offset0_s, double drift0_ppm, double rotation0_rad,
                                     const Eigen::Vector2d& translation0_cm, const TrajectoryFitOptions& o) {
  TrajectoryFit fit;
  fit.samples = static_cast<int>(samples.size());
  fit.offset_s = offset0_s;
  fit.drift_ppm = drift0_ppm;
  const ParameterLayout layout = LayOutParameters(paths, samples, o);
  if (layout.groups == 0) {
    fit.reason = "no labelled touch samples";
    return fit;
  }
  Eigen::VectorXd p = Eigen::VectorXd::Zero(layout.num_params);
  p[0] = offset0_s;
  p[1] = drift0_ppm;
  p[2] = rotation0_rad;
  for (int g = 0; g < layout.groups; ++g) p.segment<2>(3 + 2 * g) = translation0_cm;
  TrajectoryProblem problem(paths, samples, o, layout, o.fit_drift ? 0.0 : drift0_ppm);
  if (!SelectSamples(problem, p, &fit) || !IterateGaussNewton(problem, &p, &fit)) return fit;
  const ClockCovariance covariance = EstimateCovariance(problem, p);
  WriteSolution(problem, p, covariance, &fit);
  fit.ok = AcceptSolution(samples, p, covariance, offset0_s, drift0_ppm, o, &fit);
  return fit;
}

}  // namespace handpose::sync
