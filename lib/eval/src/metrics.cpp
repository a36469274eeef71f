#include "handpose/eval/metrics.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include <fmt/format.h>

#include "handpose/core/error.hpp"
#include "handpose/core/units.hpp"
#include "samples_source.hpp"

namespace handpose::eval {
namespace {

std::size_t U(std::int64_t i) { return static_cast<std::size_t>(i); }

}  // namespace

void CheckLikelihoods(const Eigen::MatrixXf& l, const io::GraspSamples& s, const std::string& what) {
  if (l.rows() != s.size() || l.cols() != s.num_classes())
    throw InputError::At(what, "likelihoods", fmt::format("{} x {} (frames x classes of {})", s.size(), s.num_classes(), SourceOf(s)),
                         fmt::format("{} x {}", l.rows(), l.cols()));
  for (Eigen::Index i = 0; i < l.rows(); ++i)
    for (Eigen::Index c = 0; c < l.cols(); ++c)
      if (!std::isfinite(l(i, c)))
        throw InputError::At(what, fmt::format("likelihoods row {} column {}", i, c), "a finite value", fmt::format("{}", l(i, c)));
}

std::vector<std::int32_t> Argmax(const Eigen::MatrixXf& l) {
  std::vector<std::int32_t> out(static_cast<std::size_t>(l.rows()), 0);
  for (Eigen::Index i = 0; i < l.rows(); ++i) {
    Eigen::Index best = 0;
    for (Eigen::Index c = 1; c < l.cols(); ++c)
      if (l(i, c) > l(i, best)) best = c;
    out[static_cast<std::size_t>(i)] = static_cast<std::int32_t>(best);
  }
  return out;
}

ErrorRates ComputeErrors(std::span<const std::int32_t> labels, std::span<const std::int32_t> predicted) {
  if (labels.size() != predicted.size())
    throw Error(fmt::format("ComputeErrors: {} labels but {} predictions", labels.size(), predicted.size()));
  ErrorRates r;
  std::int64_t wrong = 0, grasp_wrong = 0;
  for (std::size_t i = 0; i < labels.size(); ++i) {
    const bool miss = labels[i] != predicted[i];
    ++r.frames;
    wrong += miss;
    if (labels[i] != 0) {
      ++r.grasp_frames;
      grasp_wrong += miss;
    }
  }
  r.error = r.frames ? static_cast<double>(wrong) / static_cast<double>(r.frames) : kNaN;
  r.grasp_error = r.grasp_frames ? static_cast<double>(grasp_wrong) / static_cast<double>(r.grasp_frames) : kNaN;
  return r;
}

double ChanceError(int num_classes) {
  if (num_classes < 1) throw Error(fmt::format("ChanceError: {} classes", num_classes));
  return 1.0 - 1.0 / num_classes;
}

Eigen::MatrixXd ConfusionCounts(std::span<const std::int32_t> labels, std::span<const std::int32_t> predicted, int num_classes) {
  if (labels.size() != predicted.size())
    throw Error(fmt::format("ConfusionCounts: {} labels but {} predictions", labels.size(), predicted.size()));
  Eigen::MatrixXd m = Eigen::MatrixXd::Zero(num_classes, num_classes);
  for (std::size_t i = 0; i < labels.size(); ++i) {
    if (labels[i] < 0 || labels[i] >= num_classes || predicted[i] < 0 || predicted[i] >= num_classes)
      throw Error(fmt::format("ConfusionCounts: frame {}: class {} / {} outside 0..{}", i, labels[i], predicted[i], num_classes - 1));
    m(labels[i], predicted[i]) += 1;
  }
  return m;
}

Eigen::MatrixXd GraspConfusionCounts(std::span<const std::int32_t> labels, const Eigen::MatrixXf& likelihoods) {
  const auto c = likelihoods.cols();
  if (static_cast<std::size_t>(likelihoods.rows()) != labels.size())
    throw Error(fmt::format("GraspConfusionCounts: {} labels but {} likelihood rows", labels.size(), likelihoods.rows()));
  if (c < 2) throw Error(fmt::format("GraspConfusionCounts: {} classes; expected idle and at least one grasp", c));
  Eigen::MatrixXd m = Eigen::MatrixXd::Zero(c - 1, c - 1);
  for (std::size_t i = 0; i < labels.size(); ++i) {
    if (labels[i] < 0 || labels[i] >= c) throw Error(fmt::format("GraspConfusionCounts: frame {}: class {} outside 0..{}", i, labels[i], c - 1));
    if (labels[i] == 0) continue;
    Eigen::Index best = 0;
    likelihoods.row(static_cast<Eigen::Index>(i)).tail(c - 1).maxCoeff(&best);
    m(labels[i] - 1, best) += 1;
  }
  return m;
}

Eigen::MatrixXd NormalizeRows(const Eigen::MatrixXd& counts) {
  Eigen::MatrixXd m = counts;
  for (Eigen::Index r = 0; r < m.rows(); ++r) {
    const double sum = m.row(r).sum();
    if (sum > 0)
      m.row(r) /= sum;
    else
      m.row(r).setConstant(kNaN);
  }
  return m;
}

std::vector<double> TrueClassLikelihood(const Eigen::MatrixXf& l, std::span<const std::int32_t> labels) {
  if (static_cast<std::size_t>(l.rows()) != labels.size())
    throw Error(fmt::format("TrueClassLikelihood: {} rows but {} labels", l.rows(), labels.size()));
  std::vector<double> out(labels.size());
  for (std::size_t i = 0; i < labels.size(); ++i) {
    if (labels[i] < 0 || labels[i] >= l.cols()) throw Error(fmt::format("TrueClassLikelihood: frame {}: label {}", i, labels[i]));
    out[i] = l(static_cast<Eigen::Index>(i), labels[i]);
  }
  return out;
}

report::TTestResult CompareTrueClassLikelihood(const Eigen::MatrixXf& a, const Eigen::MatrixXf& b,
                                               std::span<const std::int32_t> labels) {
  const std::vector<double> la = TrueClassLikelihood(a, labels), lb = TrueClassLikelihood(b, labels);
  return report::PairedTTest(la, lb);
}

std::vector<GraspInstance> GraspInstances(const io::GraspSamples& s) {
  std::vector<GraspInstance> out;
  for (const io::TrialSpan& span : io::TrialSpans(s)) {
    std::int64_t r = span.begin;
    while (r < span.end) {
      const std::int32_t label = s.label[U(r)];
      std::int64_t e = r + 1;
      while (e < span.end && s.label[U(e)] == label) ++e;
      if (label != 0) {
        GraspInstance g;
        g.begin = r;
        g.end = e;
        g.label = label;
        g.trial = span.trial;
        g.subject = s.subject[U(r)];
        // The touching point is a frame index of this trial; the instance's own frames say which.
        std::int32_t touch = -1;
        for (std::int64_t k = r; k < e && touch < 0; ++k) touch = s.touch_frame[U(k)];
        if (touch >= 0) {
          const auto first = s.frame_index.begin() + span.begin, last = s.frame_index.begin() + span.end;
          const auto it = std::lower_bound(first, last, touch);
          if (it != last && *it == touch) g.touch_row = span.begin + (it - first);
        }
        out.push_back(g);
      }
      r = e;
    }
  }
  return out;
}

std::int64_t NormalisedRow(const GraspInstance& g, int step, int steps, bool to_touch) {
  const std::int64_t end = to_touch ? g.touch_row + 1 : g.end;
  const std::int64_t len = end - g.begin;
  const auto offset = static_cast<std::int64_t>(std::floor((step + 0.5) * static_cast<double>(len) / steps));
  return g.begin + std::clamp<std::int64_t>(offset, 0, len - 1);
}

Eigen::MatrixXd LikelihoodOverNormalisedTime(const io::GraspSamples& s, const Eigen::MatrixXf& l, std::int32_t label,
                                             int steps, bool to_touch, std::int64_t* instances) {
  CheckLikelihoods(l, s, "LikelihoodOverNormalisedTime");
  Eigen::MatrixXd sum = Eigen::MatrixXd::Zero(steps, l.cols());
  std::int64_t used = 0;
  for (const GraspInstance& g : GraspInstances(s)) {
    if (g.label != label) continue;
    if (to_touch && (g.touch_row < g.begin)) continue;
    ++used;
    for (int k = 0; k < steps; ++k) sum.row(k) += l.row(NormalisedRow(g, k, steps, to_touch)).cast<double>();
  }
  if (instances) *instances = used;
  if (used == 0) return Eigen::MatrixXd::Constant(steps, l.cols(), kNaN);
  return sum / static_cast<double>(used);
}

AccuracyCurve AccuracyOverNormalisedTime(const io::GraspSamples& s, const Eigen::MatrixXf& l, int steps) {
  CheckLikelihoods(l, s, "AccuracyOverNormalisedTime");
  const std::vector<std::int32_t> pred = Argmax(l);
  AccuracyCurve c;
  std::vector<std::int64_t> correct(static_cast<std::size_t>(steps), 0);
  c.count.assign(static_cast<std::size_t>(steps), 0);
  for (const GraspInstance& g : GraspInstances(s))
    for (int k = 0; k < steps; ++k) {
      ++c.count[static_cast<std::size_t>(k)];
      correct[static_cast<std::size_t>(k)] += pred[U(NormalisedRow(g, k, steps))] == g.label;
    }
  for (int k = 0; k < steps; ++k) {
    c.x.push_back(k);
    const auto n = c.count[static_cast<std::size_t>(k)];
    c.accuracy.push_back(n ? static_cast<double>(correct[static_cast<std::size_t>(k)]) / static_cast<double>(n) : kNaN);
  }
  return c;
}

double MedianFrameInterval(const io::GraspSamples& s) {
  std::vector<double> dt;
  for (const io::TrialSpan& span : io::TrialSpans(s))
    for (std::int64_t r = span.begin + 1; r < span.end; ++r) dt.push_back(s.time_s[U(r)] - s.time_s[U(r - 1)]);
  if (dt.empty()) throw InputError::At(SourceOf(s), "/frames/time_s", "a trial with two frames or more", "none");
  return report::Median(dt);
}

AccuracyCurve AccuracyBeforeTouch(const io::GraspSamples& s, const Eigen::MatrixXf& l, double window_s) {
  CheckLikelihoods(l, s, "AccuracyBeforeTouch");
  const double dt = MedianFrameInterval(s);
  if (!(dt > 0)) throw InputError::At(SourceOf(s), "/frames/time_s", "a positive median frame interval", fmt::format("{}", dt));
  const auto max_d = static_cast<int>(std::floor(window_s / dt + 1e-6));
  const std::vector<std::int32_t> pred = Argmax(l);
  std::vector<std::int64_t> correct(U(max_d + 1), 0), count(U(max_d + 1), 0);
  for (const GraspInstance& g : GraspInstances(s)) {
    if (g.touch_row < g.begin || g.touch_row >= g.end) continue;  // touching point outside the labelled grasp
    for (int d = 0; d <= max_d; ++d) {
      const std::int64_t row = g.touch_row - d;
      if (row < g.begin) break;
      ++count[U(d)];
      correct[U(d)] += pred[U(row)] == g.label;
    }
  }
  AccuracyCurve c;
  for (int d = max_d; d >= 0; --d) {
    c.x.push_back(-d * dt);
    c.count.push_back(count[U(d)]);
    c.accuracy.push_back(count[U(d)] ? static_cast<double>(correct[U(d)]) / static_cast<double>(count[U(d)]) : kNaN);
  }
  return c;
}

double TimeAccuracyStaysAbove(const AccuracyCurve& c, double threshold) {
  if (c.x.empty()) return kNaN;
  std::size_t i = c.x.size();
  while (i > 0 && std::isfinite(c.accuracy[i - 1]) && c.accuracy[i - 1] >= threshold) --i;
  if (i == c.x.size()) return kNaN;
  return c.x.back() - c.x[i];
}

TouchAccuracy AccuracyAtTouch(const io::GraspSamples& s, const Eigen::MatrixXf& l) {
  CheckLikelihoods(l, s, "AccuracyAtTouch");
  const std::vector<std::int32_t> pred = Argmax(l);
  TouchAccuracy t;
  std::vector<std::int64_t> correct(s.subject_names.size(), 0);
  t.per_subject_instances.assign(s.subject_names.size(), 0);
  std::int64_t all_correct = 0;
  for (const GraspInstance& g : GraspInstances(s)) {
    if (g.touch_row < 0) continue;
    const bool ok = pred[U(g.touch_row)] == g.label;
    ++t.instances;
    all_correct += ok;
    ++t.per_subject_instances[static_cast<std::size_t>(g.subject)];
    correct[static_cast<std::size_t>(g.subject)] += ok;
  }
  t.accuracy = t.instances ? static_cast<double>(all_correct) / static_cast<double>(t.instances) : kNaN;
  for (std::size_t k = 0; k < correct.size(); ++k)
    t.per_subject.push_back(t.per_subject_instances[k] ? static_cast<double>(correct[k]) / static_cast<double>(t.per_subject_instances[k]) : kNaN);
  return t;
}

}  // namespace handpose::eval
