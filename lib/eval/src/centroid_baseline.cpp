#include "handpose/eval/centroid_baseline.hpp"

#include <cmath>

#include <fmt/format.h>

#include "handpose/core/error.hpp"
#include "samples_source.hpp"

namespace handpose::eval {

Eigen::MatrixXd CentroidFeatures(const io::GraspSamples& s, int window) {
  const Eigen::Index n = s.size();
  if (s.has_vr()) {
    Eigen::MatrixXd f(n, s.vr_hand.cols() + s.vr_gaze.cols());
    f << s.vr_hand.cast<double>(), s.vr_gaze.cast<double>();
    return f;
  }
  if (!s.has_gaze())
    throw InputError::At(SourceOf(s), "/frames/gaze_rel", "gaze or VR features for the centroid baseline", "neither");
  Eigen::MatrixXd f = Eigen::MatrixXd::Zero(n, 5);
  for (Eigen::Index i = 0; i < n; ++i) {
    const bool valid = s.gaze_valid[static_cast<std::size_t>(i)] != 0;
    f(i, 2) = valid ? 1.0 : 0.0;
    if (valid) f.block(i, 0, 1, 2) = s.gaze_rel.row(i).cast<double>();
  }
  const std::vector<io::WindowRange> windows = io::Windows(s, window);
  for (Eigen::Index i = 0; i < n; ++i) {
    const io::WindowRange w = windows[static_cast<std::size_t>(i)];
    int count = 0;
    for (std::int64_t r = w.begin; r < w.end; ++r)
      if (f(r, 2) > 0) {
        f.block(i, 3, 1, 2) += f.block(r, 0, 1, 2);
        ++count;
      }
    if (count) f.block(i, 3, 1, 2) /= count;
  }
  return f;
}

CentroidModel FitCentroid(const io::GraspSamples& train, int window) {
  CentroidModel m;
  m.window = window;
  const Eigen::MatrixXd f = CentroidFeatures(train, window);
  m.mean = f.colwise().mean();
  m.scale = ((f.rowwise() - m.mean).array().square().colwise().sum() / std::max<Eigen::Index>(1, f.rows() - 1)).sqrt();
  for (Eigen::Index c = 0; c < m.scale.size(); ++c)
    if (!(m.scale(c) > 1e-12)) m.scale(c) = 1.0;
  const Eigen::MatrixXd z = (f.rowwise() - m.mean).array().rowwise() / m.scale.array();
  m.centroids = Eigen::MatrixXd::Zero(train.num_classes(), f.cols());
  std::vector<int> count(static_cast<std::size_t>(train.num_classes()), 0);
  for (Eigen::Index i = 0; i < z.rows(); ++i) {
    const int l = train.label[static_cast<std::size_t>(i)];
    m.centroids.row(l) += z.row(i);
    ++count[static_cast<std::size_t>(l)];
  }
  for (int c = 0; c < train.num_classes(); ++c) {
    if (count[static_cast<std::size_t>(c)] == 0)
      throw InputError::At(SourceOf(train), "/frames/label", fmt::format("training frames of class '{}'", train.class_names[static_cast<std::size_t>(c)]), "none");
    m.centroids.row(c) /= count[static_cast<std::size_t>(c)];
  }
  return m;
}

Eigen::MatrixXf PredictCentroid(const CentroidModel& m, const io::GraspSamples& test) {
  const Eigen::MatrixXd f = CentroidFeatures(test, m.window);
  if (f.cols() != m.centroids.cols())
    throw InputError::At(SourceOf(test), "features", fmt::format("{} centroid features", m.centroids.cols()), std::to_string(f.cols()));
  const Eigen::MatrixXd z = (f.rowwise() - m.mean).array().rowwise() / m.scale.array();
  Eigen::MatrixXf out(z.rows(), m.centroids.rows());
  for (Eigen::Index i = 0; i < z.rows(); ++i) {
    Eigen::VectorXd logit(m.centroids.rows());
    for (Eigen::Index c = 0; c < m.centroids.rows(); ++c) logit(c) = -0.5 * (z.row(i) - m.centroids.row(c)).squaredNorm();
    logit.array() -= logit.maxCoeff();
    const Eigen::VectorXd p = logit.array().exp();
    out.row(i) = (p / p.sum()).transpose().cast<float>();
  }
  return out;
}

}  // namespace handpose::eval
