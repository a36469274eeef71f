#include "handpose/runtime/streaming_estimator.hpp"

#include <algorithm>
#include <cmath>
#include <cstdarg>
#include <cstdio>
#include <limits>

namespace handpose::runtime {

namespace {

using Assignment = std::array<std::int8_t, kFingers>;

// Every injective map of k contacts to five fingers, lexicographic (as lib/estimation's
// AllAssignments, so ties resolve to the same assignment). Fixed storage: no heap.
struct AssignmentTable {
  std::array<std::array<Assignment, 120>, kFingers + 1> lists{};
  std::array<int, kFingers + 1> counts{};
  AssignmentTable() {
    for (int k = 1; k <= kFingers; ++k) {
      Assignment cur;
      cur.fill(-1);
      bool used[kFingers] = {};
      Fill(k, 0, &cur, used);
    }
  }
  void Fill(int k, int pos, Assignment* cur, bool* used) {
    if (pos == k) {
      lists[k][counts[k]++] = *cur;
      return;
    }
    for (int f = 0; f < kFingers; ++f) {
      if (used[f]) continue;
      used[f] = true;
      (*cur)[pos] = static_cast<std::int8_t>(f);
      Fill(k, pos + 1, cur, used);
      used[f] = false;
    }
    (*cur)[pos] = -1;
  }
};

const AssignmentTable& Assignments() {
  static const AssignmentTable table;
  return table;
}

}  // namespace

StreamingEstimator::StreamingEstimator(std::shared_ptr<const EstimationModel> model) : model_(std::move(model)) {
  if (!model_) throw RuntimeError(Status::kInvalidArgument, "streaming estimator: null model");
  phi_.resize(model_->num_features(), 120);
  wrap_correction_.resize(static_cast<Eigen::Index>(model_->wrap_dofs().size()), 120);
  scratch_.resize(model_->space_dim());
  rotated_.resize(model_->space_dim(), 120);
  Assignments();  // built once here, not in the first frame
  Reset();
}

void StreamingEstimator::Reset() {
  num_labels_ = 0;
  frames_since_relabel_ = 0;
  confidence_ = 0.0;
  label_distance_sq_ = 0.0;
}

Status StreamingEstimator::Fail(Status status, const char* format, ...) {
  std::va_list args;
  va_start(args, format);
  std::vsnprintf(error_, sizeof(error_), format, args);
  va_end(args);
  return status;
}

void StreamingEstimator::Features(const double (&pos)[kFingers][2], std::uint8_t mask, double* origin,
                                  double* phi) const {
  const EstimationModelData& d = model_->data();
  // Leftmost contact: smallest x, ties smaller y, then lower finger (touch.cpp's rule).
  int o = -1;
  for (int f = 0; f < kFingers; ++f) {
    if (!((mask >> f) & 1u)) continue;
    if (o < 0 || pos[f][0] < pos[o][0] || (pos[f][0] == pos[o][0] && pos[f][1] < pos[o][1])) o = f;
  }
  origin[0] = pos[o][0];
  origin[1] = pos[o][1];
  double u[kNumInputs];
  for (int f = 0; f < kFingers; ++f) {
    const bool down = (mask >> f) & 1u;
    u[2 * f] = down ? pos[f][0] - origin[0] : d.lifted_value_in;
    u[2 * f + 1] = down ? pos[f][1] - origin[1] : d.lifted_value_in;
    u[10 + f] = down ? 1.0 : 0.0;
  }
  ExpandFeatures(d.degree, u, phi);
}

void StreamingEstimator::EvaluateRelative(const double (&pos)[kFingers][2], std::uint8_t mask, double* origin,
                                          double* relative) {
  alignas(32) double buffer[kMaxFeatures];
  Features(pos, mask, origin, buffer);
  const Eigen::Map<const Eigen::VectorXd> phi(buffer, model_->num_features());
  Eigen::Map<Eigen::VectorXd> q(relative, model_->num_dofs());
  q.noalias() = model_->data().coefficients * phi;
  for (int w : model_->wrap_dofs()) q[w] = WrapAngleRad(q[w]);
}

void StreamingEstimator::MapAssignments(int k) {
  // In blocks of features x assignments small enough that Eigen's GEMM packs them on the
  // stack (alloca below EIGEN_STACK_ALLOCATION_LIMIT): no heap allocation per frame.
  constexpr Eigen::Index kFeatureBlock = 64, kAssignmentBlock = 32;
  const Eigen::MatrixXd& map = model_->labelling_map();
  const Eigen::Index features = map.cols();
  for (Eigen::Index a0 = 0; a0 < k; a0 += kAssignmentBlock) {
    const Eigen::Index na = std::min<Eigen::Index>(kAssignmentBlock, k - a0);
    auto out = rotated_.middleCols(a0, na);
    out.colwise() = model_->labelling_offset();
    if (model_->labelling_wrap_map().cols() > 0)
      out.noalias() += model_->labelling_wrap_map() * wrap_correction_.middleCols(a0, na);
    for (Eigen::Index f0 = 0; f0 < features; f0 += kFeatureBlock) {
      const Eigen::Index nf = std::min(kFeatureBlock, features - f0);
      out.noalias() += map.middleCols(f0, nf) * phi_.block(f0, a0, nf, na);
    }
  }
}

Status StreamingEstimator::EstimateLabelled(const double (&position_in)[kFingers][2], std::uint8_t down_mask,
                                            double* pose) {
  if (pose == nullptr) return Fail(Status::kInvalidArgument, "estimate: null pose buffer");
  down_mask &= 0x1Fu;
  if (down_mask == 0) return Fail(Status::kNoContacts, "estimate: no finger down");
  for (int f = 0; f < kFingers; ++f)
    if (((down_mask >> f) & 1u) && !(std::isfinite(position_in[f][0]) && std::isfinite(position_in[f][1])))
      return Fail(Status::kInput, "estimate: finger %d: expected a finite position, got NaN/inf", f);
  double origin[2];
  EvaluateRelative(position_in, down_mask, origin, pose);
  pose[model_->root_tx()] += origin[0] * kCmPerInch;
  pose[model_->root_ty()] += origin[1] * kCmPerInch;
  return Status::kOk;
}

Status StreamingEstimator::Update(const Contact* contacts, int n, double* pose, FrameInfo* info) {
  if (pose == nullptr) return Fail(Status::kInvalidArgument, "update: null pose buffer");
  if (n < 0 || n > kFingers) return Fail(Status::kInput, "update: expected 0 to 5 contacts, got %d", n);
  if (n > 0 && contacts == nullptr) return Fail(Status::kInvalidArgument, "update: null contact array for %d contacts", n);
  if (info != nullptr) *info = FrameInfo{};
  if (n == 0) {
    if (info != nullptr) {
      info->finger.fill(-1);
      info->confidence = confidence_;
    }
    return Fail(Status::kNoContacts, "update: no contacts");
  }
  double x_in[kFingers], y_in[kFingers];
  for (int c = 0; c < n; ++c) {
    if (!(std::isfinite(contacts[c].x) && std::isfinite(contacts[c].y)))
      return Fail(Status::kInput, "update: contact %d (id %lld): expected a finite position, got (%g, %g)", c,
                  static_cast<long long>(contacts[c].id), contacts[c].x, contacts[c].y);
    if (!model_->data().device.ToInches(contacts[c].x, contacts[c].y, units_, &x_in[c], &y_in[c]))
      return Fail(Status::kInvalidArgument, "update: pixel input, but the model's device has no pixel size");
    for (int e = 0; e < c; ++e)
      if (contacts[c].id >= 0 && contacts[e].id == contacts[c].id)
        return Fail(Status::kInput, "update: contacts %d and %d: expected distinct ids, got %lld twice", e, c,
                    static_cast<long long>(contacts[c].id));
  }
  Assignment assignment;
  assignment.fill(-1);
  bool known = true;
  for (int c = 0; c < n && known; ++c) {
    known = false;
    for (int l = 0; l < num_labels_; ++l)
      if (contacts[c].id >= 0 && label_id_[l] == contacts[c].id) {
        assignment[c] = label_finger_[l];
        known = true;
      }
  }
  double pos[kFingers][2] = {};
  const auto apply = [&](const Assignment& a) {
    std::uint8_t mask = 0;
    for (int c = 0; c < n; ++c) {
      pos[a[c]][0] = x_in[c];
      pos[a[c]][1] = y_in[c];
      mask = static_cast<std::uint8_t>(mask | (1u << a[c]));
    }
    return mask;
  };
  double origin[2] = {0, 0};
  int candidates = 0;
  if (known) {
    ++frames_since_relabel_;
    EvaluateRelative(pos, apply(assignment), origin, pose);
  } else {
    const AssignmentTable& table = Assignments();
    const int k = table.counts[n];
    const KdTree& tree = model_->tree();
    // Every assignment's database-space point first, all in one product (linear in the
    // features but for the wrapping DOFs' corrections), then an upper bound on its nearest
    // distance (its KD leaf): searching in increasing bound order makes the second-best
    // score, which bounds every later search, tight after a few candidates. The result is
    // order-independent: the winner is the smallest score, ties to the lexicographically
    // first assignment (as lib/estimation), and the margin uses the exact second-smallest.
    const EstimationModelData& d = model_->data();
    const std::vector<int>& wraps = model_->wrap_dofs();
    for (int a = 0; a < k; ++a) {
      double* phi = phi_.col(a).data();
      Features(pos, apply(table.lists[n][a]), origin, phi);
      const Eigen::Map<const Eigen::VectorXd> features(phi, model_->num_features());
      for (std::size_t j = 0; j < wraps.size(); ++j) {
        const int w = wraps[j];
        const double raw = d.coefficients.row(w).dot(features);
        const double mapped = d.space_center[w] + WrapAngleRad(WrapAngleRad(raw) - d.space_center[w]);
        wrap_correction_(static_cast<Eigen::Index>(j), a) = mapped - d.space_scale[w] * raw;
      }
    }
    MapAssignments(k);
    for (int a = 0; a < k; ++a) {
      order_[a] = a;
      descent_bound_[a] = tree.DescentBound(rotated_.col(a).data());
    }
    std::sort(order_.begin(), order_.begin() + k, [&](int x, int y) {
      return descent_bound_[x] < descent_bound_[y] || (descent_bound_[x] == descent_bound_[y] && x < y);
    });
    double best = std::numeric_limits<double>::infinity(), second = best;
    int best_a = 0;
    for (int i = 0; i < k; ++i) {
      const int a = order_[i];
      // "<= second": an assignment tying the best must still be seen for the tie rule.
      const double bound = std::nextafter(second, std::numeric_limits<double>::infinity());
      double d = 0;
      if (tree.NearestRotated(rotated_.col(a).data(), bound, &d, scratch_.data()) < 0) continue;
      if (d < best || (d == best && a < best_a)) {
        second = best;
        best = d;
        best_a = a;
      } else {
        second = std::min(second, d);
      }
    }
    candidates = k;
    assignment = table.lists[n][best_a];
    EvaluateRelative(pos, apply(assignment), origin, pose);
    num_labels_ = 0;
    for (int c = 0; c < n; ++c)
      if (contacts[c].id >= 0) {
        label_id_[num_labels_] = contacts[c].id;
        label_finger_[num_labels_] = assignment[c];
        ++num_labels_;
      }
    frames_since_relabel_ = 0;
    label_distance_sq_ = best;
    confidence_ = std::isfinite(second) && second > 0 ? 1.0 - best / second : 0.0;
  }
  pose[model_->root_tx()] += origin[0] * kCmPerInch;
  pose[model_->root_ty()] += origin[1] * kCmPerInch;
  if (info != nullptr) {
    info->num_contacts = n;
    info->relabelled = !known;
    info->candidates = candidates;
    info->frames_since_relabel = frames_since_relabel_;
    info->confidence = confidence_;
    info->label_distance_sq = label_distance_sq_;
    info->finger = assignment;
  }
  return Status::kOk;
}

}  // namespace handpose::runtime
