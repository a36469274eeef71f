#include "handpose/core/config_keys.hpp"
#include "handpose/sync/marker_fit.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <memory>

#include <ceres/ceres.h>
#include <Eigen/Geometry>
#include <fmt/format.h>
#include <toml++/toml.h>

#include "handpose/core/atomic_file.hpp"
#include "handpose/core/error.hpp"
#include "handpose/core/logging.hpp"
#include "handpose/core/units.hpp"
#include "handpose/kinematics/forward_kinematics.hpp"
#include "handpose/sync/tablet.hpp"

namespace handpose::sync {
namespace {

using kinematics::HandModel;
using kinematics::HandModelData;

// Forward kinematics shared by the residual blocks of one pose: Ceres evaluates
// the blocks one after another with the same parameter values.
struct FkCache {
  explicit FkCache(const HandModel& m) : model(&m), data(m), q(Eigen::VectorXd::Constant(m.num_dofs(), std::nan(""))) {}
  const HandModelData& At(const double* x) {
    if (std::memcmp(x, q.data(), sizeof(double) * static_cast<std::size_t>(q.size())) != 0) {
      std::memcpy(q.data(), x, sizeof(double) * static_cast<std::size_t>(q.size()));
      kinematics::ForwardKinematics(*model, q, &data);
    }
    return data;
  }
  const HandModel* model;
  HandModelData data;
  Eigen::VectorXd q;
};

// r = t + s (p(q, site + delta) - t) - y, cm; blocks: pose, scale (1), delta (3).
class MarkerCost final : public ceres::CostFunction {
 public:
  MarkerCost(FkCache* cache, int joint, Eigen::Vector3d site_cm, Eigen::Vector3d observed_cm)
      : cache_(cache), joint_(joint), site_(std::move(site_cm)), y_(std::move(observed_cm)) {
    set_num_residuals(3);
    mutable_parameter_block_sizes()->push_back(cache->model->num_dofs());
    mutable_parameter_block_sizes()->push_back(1);
    mutable_parameter_block_sizes()->push_back(3);
  }
  bool Evaluate(double const* const* x, double* residuals, double** jacobians) const override {
    const HandModel& model = *cache_->model;
    const HandModelData& data = cache_->At(x[0]);
    const double s = x[1][0];
    const Eigen::Vector3d delta(x[2][0], x[2][1], x[2][2]);
    const Eigen::Isometry3d& frame = data.joint_world[static_cast<std::size_t>(joint_)];
    const Eigen::Vector3d p = frame * (site_ + delta);
    const Eigen::Vector3d t(x[0][0], x[0][1], x[0][2]);
    Eigen::Map<Eigen::Vector3d> r(residuals);
    r = t + s * (p - t) - y_;
    if (jacobians == nullptr) return true;
    const int nd = model.num_dofs();
    if (jacobians[0] != nullptr) {
      jac_.resize(3, nd);
      kinematics::PointJacobian(model, data, joint_, p, jac_);
      Eigen::Map<Eigen::Matrix<double, 3, Eigen::Dynamic, Eigen::RowMajor>> j(jacobians[0], 3, nd);
      j = s * jac_;
      j.leftCols<3>() = Eigen::Matrix3d::Identity();  // dp/dt = I, so d(t + s (p - t))/dt = I
    }
    if (jacobians[1] != nullptr) {
      Eigen::Map<Eigen::Vector3d> js(jacobians[1]);
      js = p - t;
    }
    if (jacobians[2] != nullptr) {
      Eigen::Map<Eigen::Matrix<double, 3, 3, Eigen::RowMajor>> jd(jacobians[2]);
      jd = s * frame.linear();
    }
    return true;
  }

 private:
  FkCache* cache_;
  int joint_;
  Eigen::Vector3d site_, y_;
  mutable Eigen::Matrix3Xd jac_;
};

struct PriorCost {
  PriorCost(Eigen::Vector3d mean, double sd) : mean_(std::move(mean)), sd_(sd) {}
  template <typename T>
  bool operator()(const T* d, T* r) const {
    for (int k = 0; k < 3; ++k) r[k] = (d[k] - T(mean_[k])) / T(sd_);
    return true;
  }
  Eigen::Vector3d mean_;
  double sd_;
};
struct ScalePrior {
  explicit ScalePrior(double sd) : sd_(sd) {}
  template <typename T>
  bool operator()(const T* s, T* r) const {
    r[0] = (s[0] - T(1.0)) / T(sd_);
    return true;
  }
  double sd_;
};

// Root pose from the rigid root cluster (Kabsch), fingers at the neutral pose.
bool InitialPose(const HandModel& model, const MarkerMap& map, const std::vector<Eigen::Vector3d>& offsets, double s,
                 const Eigen::Matrix3Xd& y_cm, const std::vector<bool>& vis, Eigen::VectorXd* q) {
  std::vector<Eigen::Vector3d> a, b;
  for (std::size_t m = 0; m < map.entries.size(); ++m) {
    const MarkerMapEntry& e = map.entries[m];
    if (!e.root_cluster || !vis[m]) continue;
    a.push_back(s * offsets[m]);  // root joint: offset is in the root frame
    b.push_back(y_cm.col(static_cast<Eigen::Index>(m)));
  }
  if (a.size() < 3) return false;
  Eigen::Matrix3Xd am(3, static_cast<Eigen::Index>(a.size())), bm(3, static_cast<Eigen::Index>(a.size()));
  for (std::size_t i = 0; i < a.size(); ++i) am.col(static_cast<Eigen::Index>(i)) = a[i], bm.col(static_cast<Eigen::Index>(i)) = b[i];
  const Eigen::Matrix4d t = Eigen::umeyama(am, bm, false);
  *q = model.NeutralPose();
  q->head<3>() = t.topRightCorner<3, 1>();
  q->segment<3>(3) = ZyxFromRotation(t.topLeftCorner<3, 3>());
  return true;
}

void AddBounds(const HandModel& model, ceres::Problem* problem, double* q) {
  for (int j = 0; j < model.num_dofs(); ++j) {
    if (model.wrap_mask()[static_cast<std::size_t>(j)]) continue;
    problem->SetParameterLowerBound(q, j, model.lower_limits()[j]);
    problem->SetParameterUpperBound(q, j, model.upper_limits()[j]);
  }
}

ceres::Solver::Options SolverOptions(int iterations) {
  ceres::Solver::Options o;
  o.linear_solver_type = ceres::DENSE_NORMAL_CHOLESKY;
  o.max_num_iterations = iterations;
  o.num_threads = 1;
  o.logging_type = ceres::SILENT;
  // Marker noise is ~0.5 mm; tighter tolerances only add iterations.
  o.function_tolerance = 1e-6;
  o.parameter_tolerance = 1e-6;
  o.gradient_tolerance = 1e-8;
  return o;
}

}  // namespace

MarkerMap ReadMarkerMap(const std::filesystem::path& path, const HandModel& model) {
  const std::string src = path.string();
  toml::table doc;
  try {
    doc = toml::parse(ReadFile(path), src);
  } catch (const toml::parse_error& e) {
    throw ConfigError(fmt::format("{}: line {}: {}", src, e.source().begin.line, e.description()));
  }
  MarkerMap map;
  RejectUnknownKeys(doc, {"name", "hand_model", "marker"}, src);
  map.name = doc["name"].value_or(std::string(path.stem().string()));
  const toml::array* list = doc["marker"].as_array();
  if (list == nullptr || list->empty()) throw ConfigError(fmt::format("{}: expected [[marker]] entries", src));
  const int root = 0;
  for (std::size_t i = 0; i < list->size(); ++i) {
    const toml::table* t = (*list)[i].as_table();
    const std::string where = fmt::format("{}: marker[{}]", src, i);
    if (t == nullptr) throw ConfigError(where + ": expected a table");
    RejectUnknownKeys(*t, {"label", "joint", "site", "offset_cm"}, where);
    MarkerMapEntry e;
    const auto label = (*t)["label"].value<std::string>();
    if (!label) throw ConfigError(where + ".label: expected a string");
    e.label = *label;
    Eigen::Vector3d off = Eigen::Vector3d::Zero();
    if (const toml::array* a = (*t)["offset_cm"].as_array()) {
      if (a->size() != 3) throw ConfigError(where + ".offset_cm: expected 3 numbers");
      for (std::size_t c = 0; c < 3; ++c) {
        const auto x = (*a)[c].value<double>();
        if (!x) throw ConfigError(where + ".offset_cm: expected 3 numbers");
        off[static_cast<Eigen::Index>(c)] = *x;
      }
    }
    if (const auto site = (*t)["site"].value<std::string>()) {
      const int m = model.FindMarker(*site);
      if (m < 0) throw ConfigError(fmt::format("{}.site: no marker site '{}' in {}", where, *site, model.name()));
      e.joint = model.markers()[static_cast<std::size_t>(m)].joint;
      e.offset_cm = model.markers()[static_cast<std::size_t>(m)].offset_cm + off;
    } else if (const auto joint = (*t)["joint"].value<std::string>()) {
      e.joint = model.FindJoint(*joint);
      if (e.joint < 0) throw ConfigError(fmt::format("{}.joint: no joint '{}' in {}", where, *joint, model.name()));
      e.offset_cm = off;
    } else {
      throw ConfigError(where + ": expected `joint` (with offset_cm) or `site`");
    }
    e.root_cluster = e.joint == root;
    map.entries.push_back(e);
  }
  return map;
}

MarkerMap MarkerMapFromModel(const HandModel& model, const std::vector<std::string>& labels,
                             const std::map<std::string, std::string>& rename) {
  MarkerMap map;
  map.name = model.name();
  for (const std::string& label : labels) {
    auto it = rename.find(label);
    const std::string site = it == rename.end() ? label : it->second;
    const int m = model.FindMarker(site);
    if (m < 0) continue;
    const kinematics::Site& s = model.markers()[static_cast<std::size_t>(m)];
    map.entries.push_back({label, s.joint, s.offset_cm, s.joint == 0});
  }
  return map;
}

Eigen::Matrix3Xd PredictMarkers(const HandModel& model, const MarkerMap& map, const Eigen::VectorXd& pose, double s,
                                const std::vector<Eigen::Vector3d>& offsets) {
  HandModelData data(model);
  kinematics::ForwardKinematics(model, pose, &data);
  Eigen::Matrix3Xd out(3, static_cast<Eigen::Index>(map.entries.size()));
  const Eigen::Vector3d t = pose.head<3>();
  for (std::size_t m = 0; m < map.entries.size(); ++m) {
    const Eigen::Vector3d p = data.joint_world[static_cast<std::size_t>(map.entries[m].joint)] * offsets[m];
    out.col(static_cast<Eigen::Index>(m)) = t + s * (p - t);
  }
  return out;
}

MarkerFitResult FitMarkers(const HandModel& model, const io::MocapRecording& rec, const MarkerMap& map,
                           const MarkerFitOptions& o, int first, int count) {
  const std::string file = rec.metadata.source_format.empty() ? "mocap recording" : rec.metadata.source_format + " recording";
  const int nm = static_cast<int>(map.entries.size());
  const int n = rec.num_frames();
  if (count < 0 || first + count > n) count = n - first;
  std::vector<int> column(static_cast<std::size_t>(nm), -1);
  int root_markers = 0;
  for (int m = 0; m < nm; ++m) {
    const auto idx = rec.MarkerIndex(map.entries[static_cast<std::size_t>(m)].label);
    if (!idx) throw InputError::At(file, "marker map " + map.name, "label " + map.entries[static_cast<std::size_t>(m)].label, "no such marker in the recording");
    column[static_cast<std::size_t>(m)] = *idx;
    root_markers += map.entries[static_cast<std::size_t>(m)].root_cluster;
  }
  if (root_markers < 3)
    throw InputError::At(file, "marker map " + map.name, "at least 3 markers rigid with the root",
                         fmt::format("{}", root_markers));
  auto observed = [&](int i, Eigen::Matrix3Xd* y, std::vector<bool>* vis) {
    y->resize(3, nm);
    vis->assign(static_cast<std::size_t>(nm), false);
    int k = 0;
    for (int m = 0; m < nm; ++m) {
      const int c = column[static_cast<std::size_t>(m)];
      if (!rec.visible(i, c)) continue;
      y->col(m) = rec.positions_mm[static_cast<std::size_t>(i)].col(c) / kMmPerCm;
      (*vis)[static_cast<std::size_t>(m)] = true;
      ++k;
    }
    return k;
  };

  MarkerFitResult res;
  res.offsets_cm.resize(static_cast<std::size_t>(nm));
  for (int m = 0; m < nm; ++m) res.offsets_cm[static_cast<std::size_t>(m)] = map.entries[static_cast<std::size_t>(m)].offset_cm;
  FkCache cache(model);

  // Adds the marker residuals of one frame; returns the residual ids.
  auto add_frame = [&](ceres::Problem* problem, FkCache* c, double* q, const Eigen::Matrix3Xd& y,
                       const std::vector<bool>& vis, double* scale, std::vector<Eigen::Vector3d>* offsets) {
    for (int m = 0; m < nm; ++m) {
      if (!vis[static_cast<std::size_t>(m)]) continue;
      problem->AddResidualBlock(new MarkerCost(c, map.entries[static_cast<std::size_t>(m)].joint, Eigen::Vector3d::Zero(), y.col(m)),
                                new ceres::HuberLoss(o.huber_cm), q, scale, (*offsets)[static_cast<std::size_t>(m)].data());
    }
    AddBounds(model, problem, q);
  };
  auto rms_of = [&](const Eigen::VectorXd& q, const Eigen::Matrix3Xd& y, const std::vector<bool>& vis, double s,
                    const std::vector<Eigen::Vector3d>& offsets) {
    const Eigen::Matrix3Xd p = PredictMarkers(model, map, q, s, offsets);
    double ss = 0;
    int k = 0;
    for (int m = 0; m < nm; ++m)
      if (vis[static_cast<std::size_t>(m)]) ss += (p.col(m) - y.col(m)).squaredNorm(), ++k;
    return k > 0 ? kMmPerCm * std::sqrt(ss / k) : std::nan("");
  };
  // One frame with scale and offsets held fixed.
  auto fit_frame = [&](Eigen::VectorXd* q, const Eigen::Matrix3Xd& y, const std::vector<bool>& vis) {
    ceres::Problem::Options po;
    po.cost_function_ownership = ceres::TAKE_OWNERSHIP;
    ceres::Problem problem(po);
    double s = res.scale;
    std::vector<Eigen::Vector3d> offsets = res.offsets_cm;
    add_frame(&problem, &cache, q->data(), y, vis, &s, &offsets);
    problem.SetParameterBlockConstant(&s);
    for (int m = 0; m < nm; ++m)
      if (vis[static_cast<std::size_t>(m)]) problem.SetParameterBlockConstant(offsets[static_cast<std::size_t>(m)].data());
    ceres::Solver::Summary summary;
    ceres::Solve(SolverOptions(o.max_iterations), &problem, &summary);
    model.ClampToLimits(*q);
    return summary.IsSolutionUsable();
  };

  if (o.calibrate) {
    const int span = std::min(o.calibration_span, n - o.calibration_first);
    std::vector<Eigen::VectorXd> qs;
    std::vector<Eigen::Matrix3Xd> ys;
    std::vector<std::vector<bool>> viss;
    for (int k = 0; k < o.calibration_frames && span > 0; ++k) {
      const int i = o.calibration_first + static_cast<int>(static_cast<long long>(k) * span / o.calibration_frames);
      Eigen::Matrix3Xd y;
      std::vector<bool> vis;
      if (observed(i, &y, &vis) < o.min_markers) continue;
      Eigen::VectorXd q;
      if (!InitialPose(model, map, res.offsets_cm, res.scale, y, vis, &q)) continue;
      if (!fit_frame(&q, y, vis)) continue;
      qs.push_back(q);
      ys.push_back(y);
      viss.push_back(vis);
    }
    if (qs.empty())
      throw InputError::At(file, fmt::format("calibration frames {}..{}", o.calibration_first, o.calibration_first + span),
                           fmt::format("frames with >= {} visible mapped markers incl. 3 on the root", o.min_markers), "none");
    ceres::Problem::Options po;
    po.cost_function_ownership = ceres::TAKE_OWNERSHIP;
    ceres::Problem problem(po);
    std::vector<std::unique_ptr<FkCache>> caches;
    double s = 1.0;
    std::vector<Eigen::Vector3d> offsets = res.offsets_cm;
    for (std::size_t k = 0; k < qs.size(); ++k) {
      caches.push_back(std::make_unique<FkCache>(model));
      add_frame(&problem, caches.back().get(), qs[k].data(), ys[k], viss[k], &s, &offsets);
    }
    for (int m = 0; m < nm; ++m) {
      if (!problem.HasParameterBlock(offsets[static_cast<std::size_t>(m)].data())) continue;
      // Root-cluster offsets trade off against the root pose: the prior fixes the gauge.
      problem.AddResidualBlock(new ceres::AutoDiffCostFunction<PriorCost, 3, 3>(
                                   new PriorCost(map.entries[static_cast<std::size_t>(m)].offset_cm, o.offset_prior_cm)),
                               nullptr, offsets[static_cast<std::size_t>(m)].data());
    }
    problem.AddResidualBlock(new ceres::AutoDiffCostFunction<ScalePrior, 1, 1>(new ScalePrior(o.scale_prior)), nullptr, &s);
    problem.SetParameterLowerBound(&s, 0, 0.6);
    problem.SetParameterUpperBound(&s, 0, 1.6);
    ceres::Solver::Options so = SolverOptions(100);
    so.linear_solver_type = ceres::SPARSE_SCHUR;
    ceres::Solver::Summary summary;
    ceres::Solve(so, &problem, &summary);
    if (!summary.IsSolutionUsable())
      throw InputError::At(file, "marker calibration", "a converged calibration", summary.BriefReport());
    res.scale = s;
    res.offsets_cm = offsets;
    double ss = 0;
    for (std::size_t k = 0; k < qs.size(); ++k) ss += std::pow(rms_of(qs[k], ys[k], viss[k], s, offsets), 2);
    res.calibration_rms_mm = std::sqrt(ss / static_cast<double>(qs.size()));
    LogInfo("marker calibration on {} frames: bone scale {:.3f}, RMS residual {:.2f} mm", qs.size(), s,
            res.calibration_rms_mm);
  }

  res.poses.assign(static_cast<std::size_t>(n), Eigen::VectorXd());
  res.rms_mm = Eigen::VectorXd::Constant(n, std::numeric_limits<double>::quiet_NaN());
  res.markers_used = Eigen::VectorXi::Zero(n);
  Eigen::VectorXd q;
  bool warm = false;
  for (int i = first; i < first + count; ++i) {
    Eigen::Matrix3Xd y;
    std::vector<bool> vis;
    const int k = observed(i, &y, &vis);
    res.markers_used[i] = k;
    if (k < o.min_markers) {
      warm = false;
      continue;
    }
    if (!warm && !InitialPose(model, map, res.offsets_cm, res.scale, y, vis, &q)) continue;
    Eigen::VectorXd trial = q;
    if (!fit_frame(&trial, y, vis)) {
      warm = false;
      continue;
    }
    q = trial;
    warm = true;
    res.poses[static_cast<std::size_t>(i)] = q;
    res.rms_mm[i] = rms_of(q, y, vis, res.scale, res.offsets_cm);
    ++res.fitted_frames;
  }
  return res;
}

}  // namespace handpose::sync
