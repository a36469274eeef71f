#include "handpose/sync/tablet.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include <Eigen/Eigenvalues>
#include <fmt/format.h>

#include "handpose/core/error.hpp"
#include "handpose/core/rng.hpp"

namespace handpose::sync {

Eigen::Matrix3d RotationZyx(double rz, double ry, double rx) {
  return (Eigen::AngleAxisd(rz, Eigen::Vector3d::UnitZ()) * Eigen::AngleAxisd(ry, Eigen::Vector3d::UnitY()) *
          Eigen::AngleAxisd(rx, Eigen::Vector3d::UnitX()))
      .toRotationMatrix();
}

Eigen::Vector3d ZyxFromRotation(const Eigen::Matrix3d& r) {
  const double ry = std::asin(std::clamp(-r(2, 0), -1.0, 1.0));
  return {std::atan2(r(1, 0), r(0, 0)), ry, std::atan2(r(2, 1), r(2, 2))};
}

TabletPose TabletFromCorners(const Eigen::Vector3d& tl, const Eigen::Vector3d& tr, const Eigen::Vector3d& bl) {
  const Eigen::Vector3d x = (tr - tl).normalized();
  const Eigen::Vector3d y = ((bl - tl) - (bl - tl).dot(x) * x).normalized();
  TabletPose t;
  t.mocap_from_tablet_r.col(0) = x;
  t.mocap_from_tablet_r.col(1) = y;
  t.mocap_from_tablet_r.col(2) = x.cross(y);
  t.mocap_from_tablet_t_cm = tl;
  return t;
}

std::array<Eigen::Vector3d, 2> PlaneBasis(const Eigen::Vector3d& into) {
  const Eigen::Vector3d n = into.normalized();
  const Eigen::Vector3d helper = std::abs(n.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY();
  const Eigen::Vector3d e1 = (helper - helper.dot(n) * n).normalized();
  return {e1, n.cross(e1)};
}

TabletPose TabletFromPlane(const PlaneFit& plane, const Eigen::Matrix2d& r2, const Eigen::Vector2d& t2) {
  const auto [e1, e2] = PlaneBasis(plane.into);
  Eigen::Matrix<double, 3, 2> e;
  e << e1, e2;
  TabletPose t;
  t.mocap_from_tablet_r.leftCols<2>() = e * r2;
  t.mocap_from_tablet_r.col(2) = plane.into.normalized();
  t.mocap_from_tablet_t_cm = plane.point_cm + e * t2;
  return t;
}

PlaneFit FitContactPlane(const std::vector<Eigen::Vector3d>& points, double inlier_mm, std::uint64_t seed,
                         const std::string& context) {
  const int n = static_cast<int>(points.size());
  if (n < 3)
    throw InputError::At(context, "tablet plane fit", "at least 3 fingertip positions",
                         fmt::format("{}", n));
  // A fingertip beyond the contact band cannot be touching the plane: with the
  // fitted tips' ~1 mm noise hardly any contact lands there, while a plane
  // tilted through the contacts of some fingers and the hovering tips of others
  // puts many tips there. Seed 62's test session: 14 of 22290 tips more than
  // 3 mm beyond the true plane, 1219 beyond one tilted by 10 degrees that holds
  // more tips in its band; counting only tips 12 mm beyond (as before) chose the
  // tilted plane for 20 of 20 RNG seeds (docs/sync.md section 2).
  const double tol = inlier_mm / 10.0, far = tol;
  Rng rng(seed);
  // Score on a subsample; the refinement uses every point.
  std::vector<int> sample;
  const int m = std::min(n, 4000);
  for (int i = 0; i < m; ++i) sample.push_back(static_cast<int>(static_cast<long long>(i) * n / m));
  double best_score = -1;
  PlaneFit best;
  // A hypothesis needs three contact-phase tips from well-separated contacts; in
  // sessions with few long holds (about a quarter of all tips in contact, most
  // of them in a handful of clusters) 400 draws missed every such triple for 1
  // of 20 RNG seeds, 2000 for none of 40 (seed 62's test session, checked with
  // a numpy copy of this search).
  for (int it = 0; it < 2000; ++it) {
    const Eigen::Vector3d& a = points[static_cast<std::size_t>(rng.UniformInt(0, n - 1))];
    const Eigen::Vector3d& b = points[static_cast<std::size_t>(rng.UniformInt(0, n - 1))];
    const Eigen::Vector3d& c = points[static_cast<std::size_t>(rng.UniformInt(0, n - 1))];
    Eigen::Vector3d normal = (b - a).cross(c - a);
    if (normal.norm() < 1e-6) continue;
    normal.normalize();
    int in = 0, pos = 0, neg = 0;
    for (int i : sample) {
      const double d = normal.dot(points[static_cast<std::size_t>(i)] - a);
      if (std::abs(d) <= tol) ++in;
      else if (d > far) ++pos;
      else if (d < -far) ++neg;
    }
    // A contact plane has the hand on one side only (a sheet of hovering fingertips
    // has the touching ones beyond it).
    const double score = in - 10.0 * std::min(pos, neg);
    if (score > best_score) {
      best_score = score;
      best.into = pos < neg ? normal : Eigen::Vector3d(-normal);
      best.point_cm = a;
    }
  }
  if (best_score < 0.02 * m)
    throw InputError::At(context, "tablet plane fit", "fingertips resting on a common plane (contact phases)",
                         "no plane with enough fingertip positions on it");
  for (int pass = 0; pass < 3; ++pass) {
    std::vector<const Eigen::Vector3d*> in;
    for (const auto& p : points)
      if (std::abs(best.into.dot(p - best.point_cm)) <= tol) in.push_back(&p);
    if (in.size() < 3) break;
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    for (const auto* p : in) mean += *p;
    mean /= static_cast<double>(in.size());
    Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
    for (const auto* p : in) cov += (*p - mean) * (*p - mean).transpose();
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(cov);
    Eigen::Vector3d normal = es.eigenvectors().col(0);
    if (normal.dot(best.into) < 0) normal = -normal;
    best.into = normal;
    best.point_cm = mean;
    best.inliers = static_cast<int>(in.size());
    double ss = 0;
    for (const auto* p : in) ss += std::pow(normal.dot(*p - mean), 2);
    best.rms_mm = 10.0 * std::sqrt(ss / static_cast<double>(in.size()));
  }
  return best;
}

std::vector<int> AssignMinCost(const Eigen::MatrixXd& cost) {
  const int r = static_cast<int>(cost.rows()), c = static_cast<int>(cost.cols());
  if (r > c || c > 8) throw InputError(fmt::format("AssignMinCost: {} rows for {} columns", r, c));
  std::vector<int> best(static_cast<std::size_t>(r), -1), cur(static_cast<std::size_t>(r), -1);
  double best_cost = std::numeric_limits<double>::infinity();
  std::vector<bool> used(static_cast<std::size_t>(c), false);
  // Depth-first over injective maps with pruning on the partial sum.
  auto rec = [&](auto&& self, int row, double sum) -> void {
    if (sum >= best_cost) return;
    if (row == r) {
      best_cost = sum;
      best = cur;
      return;
    }
    for (int j = 0; j < c; ++j) {
      if (used[static_cast<std::size_t>(j)]) continue;
      used[static_cast<std::size_t>(j)] = true;
      cur[static_cast<std::size_t>(row)] = j;
      self(self, row + 1, sum + cost(row, j));
      used[static_cast<std::size_t>(j)] = false;
    }
  };
  rec(rec, 0, 0.0);
  return best;
}

}  // namespace handpose::sync
