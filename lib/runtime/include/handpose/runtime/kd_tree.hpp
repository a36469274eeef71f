// Exact Euclidean nearest neighbour for the runtime's labelling database: a KD-tree over the
// points rotated onto their principal axes (an orthonormal change of basis, so distances are
// unchanged up to rounding), split on the widest axis at the median and searched with an upper
// bound; leading axes carry most of the spread, so splits prune and partial sums stop early.
// Distances are SQUARED. Searching allocates nothing; the tree is immutable after
// construction and may be shared between threads.
#pragma once

#include <cstdint>
#include <limits>
#include <vector>

#include <Eigen/Core>

namespace handpose::runtime {

class KdTree {
 public:
  KdTree() = default;
  // points: dim x M (one point per column), finite.
  explicit KdTree(const Eigen::MatrixXd& points, int leaf_size = 8);

  int dim() const { return static_cast<int>(points_.rows()); }
  int size() const { return static_cast<int>(points_.cols()); }
  // Nearest point with distance_sq < bound_sq; index -1 (and bound_sq) when there is none.
  // `scratch` must hold 2 * dim() doubles.
  int Nearest(const double* query, double bound_sq, double* distance_sq, double* scratch) const;

  // The same in two steps, for callers that search many queries against one shared bound:
  // Rotate() maps a query (dim() values) into the tree's frame; NearestRotated() searches it
  // (`offsets`: dim() doubles of scratch); DescentBound() is the squared distance to the
  // nearest point of the query's own leaf, an upper bound on the nearest distance (infinity
  // for an empty tree).
  void Rotate(const double* query, double* rotated) const;
  int NearestRotated(const double* rotated, double bound_sq, double* distance_sq, double* offsets) const;
  double DescentBound(const double* rotated) const;
  int depth() const { return depth_; }
  // The frame: rotated = rotation_t() * query - rotated_mean().
  const Eigen::MatrixXd& rotation_t() const { return rotation_t_; }
  const Eigen::VectorXd& rotated_mean() const { return rotated_mean_; }

 private:
  struct Node {
    int dim = -1;        // -1: leaf
    double split = 0.0;
    std::int32_t left = -1, right = -1;
    std::int32_t begin = 0, end = 0;  // leaf range into points_ columns
  };
  int Build(int begin, int end, int depth);
  void Search(int node, double min_dist_sq, const double* q, double* offsets, double* best_sq, int* best) const;
  double LeafScan(const Node& leaf, const double* q, double* best_sq, int* best) const;

  Eigen::MatrixXd rotation_t_;       // dim x dim: rows = principal axes, largest spread first
  Eigen::VectorXd rotated_mean_;    // rotation_t_ * the points' mean
  Eigen::MatrixXd points_;           // rotated, columns in tree order
  std::vector<std::int32_t> index_;  // original column of each stored point
  std::vector<Node> nodes_;
  int leaf_size_ = 8;
  int depth_ = 0;
};

}  // namespace handpose::runtime
