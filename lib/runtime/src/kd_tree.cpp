#include "handpose/runtime/kd_tree.hpp"

#include <algorithm>
#include <numeric>

#include <Eigen/Eigenvalues>

namespace handpose::runtime {

KdTree::KdTree(const Eigen::MatrixXd& points, int leaf_size) : leaf_size_(std::max(1, leaf_size)) {
  const Eigen::Index dims = points.rows();
  index_.resize(static_cast<std::size_t>(points.cols()));
  std::iota(index_.begin(), index_.end(), 0);
  rotated_mean_ = Eigen::VectorXd::Zero(dims);
  rotation_t_ = Eigen::MatrixXd::Identity(dims, dims);
  points_ = points;
  if (points.cols() == 0) return;
  // Principal axes of the database: hand poses are strongly correlated across DOFs, so in
  // the raw axes no single coordinate separates the points and the tree prunes little.
  const Eigen::VectorXd mean = points.rowwise().mean();
  const Eigen::MatrixXd centred = points.colwise() - mean;
  if (points.cols() > 1 && dims > 1) {
    const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(centred * centred.transpose());
    if (eig.info() == Eigen::Success) rotation_t_ = eig.eigenvectors().rowwise().reverse().transpose();
  }
  rotated_mean_ = rotation_t_ * mean;
  // Queries are rotated as R q - R mean (no temporary in the per-query product): so are the points.
  const Eigen::MatrixXd rotated = (rotation_t_ * points).colwise() - rotated_mean_;
  points_ = rotated;  // reordered below
  nodes_.reserve(static_cast<std::size_t>(2 * points.cols() / leaf_size_ + 2));
  Build(0, static_cast<int>(points.cols()), 1);
  Eigen::MatrixXd ordered(dims, points.cols());
  for (std::size_t i = 0; i < index_.size(); ++i) ordered.col(static_cast<Eigen::Index>(i)) = rotated.col(index_[i]);
  points_ = std::move(ordered);
}

int KdTree::Build(int begin, int end, int depth) {
  depth_ = std::max(depth_, depth);
  const int id = static_cast<int>(nodes_.size());
  nodes_.push_back({});
  if (end - begin <= leaf_size_) {
    nodes_[id].begin = begin;
    nodes_[id].end = end;
    return id;
  }
  // Widest dimension of this cell's points.
  int best_dim = 0;
  double best_spread = -1.0;
  for (int d = 0; d < points_.rows(); ++d) {
    double lo = points_(d, index_[begin]), hi = lo;
    for (int i = begin + 1; i < end; ++i) {
      const double v = points_(d, index_[i]);
      lo = std::min(lo, v);
      hi = std::max(hi, v);
    }
    if (hi - lo > best_spread) {
      best_spread = hi - lo;
      best_dim = d;
    }
  }
  if (best_spread <= 0.0) {  // all points equal: a leaf, however many
    nodes_[id].begin = begin;
    nodes_[id].end = end;
    return id;
  }
  const int mid = begin + (end - begin) / 2;
  std::nth_element(index_.begin() + begin, index_.begin() + mid, index_.begin() + end,
                   [&](std::int32_t a, std::int32_t b) { return points_(best_dim, a) < points_(best_dim, b); });
  const double split = points_(best_dim, index_[mid]);
  const int left = Build(begin, mid, depth + 1);
  const int right = Build(mid, end, depth + 1);
  nodes_[id].dim = best_dim;
  nodes_[id].split = split;
  nodes_[id].left = left;
  nodes_[id].right = right;
  return id;
}

double KdTree::LeafScan(const Node& node, const double* q, double* best_sq, int* best) const {
  const int dims = static_cast<int>(points_.rows());
  for (int i = node.begin; i < node.end; ++i) {
    const double* p = points_.data() + static_cast<std::ptrdiff_t>(i) * dims;
    double d = 0.0;
    int k = 0;
    // Partial sums in blocks of 4 so a hopeless point is dropped early (the leading,
    // widest axes come first).
    for (; k + 4 <= dims; k += 4) {
      const double a = q[k] - p[k], b = q[k + 1] - p[k + 1], c = q[k + 2] - p[k + 2], e = q[k + 3] - p[k + 3];
      d += a * a + b * b + c * c + e * e;
      if (d >= *best_sq) break;
    }
    if (d >= *best_sq) continue;
    for (; k < dims; ++k) {
      const double a = q[k] - p[k];
      d += a * a;
    }
    if (d < *best_sq) {
      *best_sq = d;
      *best = index_[static_cast<std::size_t>(i)];
    }
  }
  return *best_sq;
}

void KdTree::Search(int node_id, double min_dist_sq, const double* q, double* offsets, double* best_sq,
                    int* best) const {
  const Node& node = nodes_[static_cast<std::size_t>(node_id)];
  if (node.dim < 0) {
    LeafScan(node, q, best_sq, best);
    return;
  }
  const double diff = q[node.dim] - node.split;
  const int near = diff < 0 ? node.left : node.right;
  const int far = diff < 0 ? node.right : node.left;
  Search(near, min_dist_sq, q, offsets, best_sq, best);
  const double old = offsets[node.dim];
  const double far_dist = min_dist_sq - old + diff * diff;
  if (far_dist < *best_sq) {
    offsets[node.dim] = diff * diff;
    Search(far, far_dist, q, offsets, best_sq, best);
    offsets[node.dim] = old;
  }
}

void KdTree::Rotate(const double* query, double* rotated) const {
  const Eigen::Index dims = points_.rows();
  Eigen::Map<Eigen::VectorXd> out(rotated, dims);
  out.noalias() = rotation_t_ * Eigen::Map<const Eigen::VectorXd>(query, dims);
  out -= rotated_mean_;
}

int KdTree::NearestRotated(const double* rotated, double bound_sq, double* distance_sq, double* offsets) const {
  int best = -1;
  double best_sq = bound_sq;
  if (!nodes_.empty()) {
    std::fill(offsets, offsets + points_.rows(), 0.0);
    Search(0, 0.0, rotated, offsets, &best_sq, &best);
  }
  *distance_sq = best_sq;
  return best;
}

double KdTree::DescentBound(const double* rotated) const {
  double best_sq = std::numeric_limits<double>::infinity();
  if (nodes_.empty()) return best_sq;
  int node = 0;
  while (nodes_[static_cast<std::size_t>(node)].dim >= 0) {
    const Node& n = nodes_[static_cast<std::size_t>(node)];
    node = rotated[n.dim] - n.split < 0 ? n.left : n.right;
  }
  int best = -1;
  return LeafScan(nodes_[static_cast<std::size_t>(node)], rotated, &best_sq, &best);
}

int KdTree::Nearest(const double* query, double bound_sq, double* distance_sq, double* scratch) const {
  Rotate(query, scratch);
  return NearestRotated(scratch, bound_sq, distance_sq, scratch + points_.rows());
}

}  // namespace handpose::runtime
