#include "handpose/sync/events.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <numeric>

#include <Eigen/Dense>

#include "handpose/core/logging.hpp"

namespace handpose::sync {
namespace {

double Median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  const auto mid = v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2);
  std::nth_element(v.begin(), mid, v.end());
  return *mid;
}

// A touch event paired with a mocap event of the same kind, `dist` apart (s) under the current lines.
struct EventPair {
  int touch, mocap;
  double dist;
};

// Mocap event times per kind (0: touch-down, 1: lift-off), sorted, and their indices.
struct EventsByKind {
  std::vector<double> time_s[2];
  std::vector<int> index[2];
};

EventsByKind MocapEventsByKind(const std::vector<ContactEvent>& mocap) {
  EventsByKind by_kind;
  for (std::size_t j = 0; j < mocap.size(); ++j) {
    by_kind.time_s[mocap[j].begin ? 0 : 1].push_back(mocap[j].time_s);
    by_kind.index[mocap[j].begin ? 0 : 1].push_back(static_cast<int>(j));
  }
  return by_kind;
}

// Candidate pairs within the window around the current lines (intercepts at t_touch = 0,
// drift as a fraction), then greedy one-to-one by distance.
std::vector<EventPair> MatchEvents(const std::vector<ContactEvent>& mocap, const std::vector<ContactEvent>& touch,
                                   const EventsByKind& mocap_by_kind, const double (&intercept_s)[2], double drift,
                                   double window) {
  std::vector<EventPair> cand;
  for (std::size_t j = 0; j < touch.size(); ++j) {
    const int kind = touch[j].begin ? 0 : 1;
    const double p = intercept_s[kind] + (1 + drift) * touch[j].time_s;
    const auto& v = mocap_by_kind.time_s[kind];
    for (auto it = std::lower_bound(v.begin(), v.end(), p - window); it != v.end() && *it <= p + window; ++it) {
      const auto idx = static_cast<std::size_t>(it - v.begin());
      cand.push_back({static_cast<int>(j), mocap_by_kind.index[kind][idx], std::abs(*it - p)});
    }
  }
  std::sort(cand.begin(), cand.end(), [](const EventPair& x, const EventPair& y) { return x.dist < y.dist; });
  std::vector<char> t_used(touch.size(), 0), m_used(mocap.size(), 0);
  std::vector<EventPair> pairs;
  for (const EventPair& c : cand) {
    if (t_used[static_cast<std::size_t>(c.touch)] || m_used[static_cast<std::size_t>(c.mocap)]) continue;
    t_used[static_cast<std::size_t>(c.touch)] = m_used[static_cast<std::size_t>(c.mocap)] = 1;
    pairs.push_back(c);
  }
  return pairs;
}

// A line fit of the matched pairs.
struct EventLineSolution {
  double intercept_s[2] = {0, 0};  // begin, end at t_touch = 0
  double drift = 0;                // fraction (ppm * 1e-6)
  double offset_se_s = 0, drift_se = 0, sigma_s = 0;
  int inliers = 0, clusters = 0;
  Eigen::VectorXd residual_s;
};

// Transitions of one episode (fingers landing together) share the hand's slowly varying
// tracking error, so they are not independent: a cluster-robust sandwich (clusters = touch
// events less than cluster_gap_s apart) replaces `cov` when it is the larger. Returns the
// number of clusters.
int ApplyClusterRobustCovariance(const std::vector<ContactEvent>& touch, const std::vector<EventPair>& pairs,
                                 const Eigen::MatrixXd& x, const Eigen::VectorXd& w, const Eigen::VectorXd& r,
                                 const Eigen::MatrixXd& bread, double cluster_gap_s, Eigen::MatrixXd* cov) {
  const auto num_pairs = static_cast<Eigen::Index>(pairs.size());
  const int p_dim = static_cast<int>(x.cols());
  std::vector<std::pair<double, Eigen::Index>> order;
  for (Eigen::Index i = 0; i < num_pairs; ++i)
    order.emplace_back(touch[static_cast<std::size_t>(pairs[static_cast<std::size_t>(i)].touch)].time_s, i);
  std::sort(order.begin(), order.end());
  Eigen::MatrixXd meat = Eigen::MatrixXd::Zero(p_dim, p_dim);
  Eigen::VectorXd score = Eigen::VectorXd::Zero(p_dim);
  int clusters = 0;
  for (std::size_t k = 0; k < order.size(); ++k) {
    if (k > 0 && order[k].first - order[k - 1].first > cluster_gap_s) {
      meat += score * score.transpose();
      score.setZero();
      ++clusters;
    }
    const Eigen::Index i = order[k].second;
    score += w[i] * r[i] * x.row(i).transpose();
  }
  meat += score * score.transpose();
  ++clusters;
  if (clusters > p_dim) {
    const Eigen::MatrixXd robust = static_cast<double>(clusters) / (clusters - p_dim) * bread * meat * bread;
    if (robust.trace() > cov->trace()) *cov = robust;
  }
  return clusters;
}

// m_j = a_kind + (1 + d) t_j by Huber IRLS (scale = 1.4826 MAD) with the drift prior;
// unknowns in centred time: [a_b + d tc, a_e + d tc, d] (with_drift) or [a_b, a_e] at a
// fixed d. Touch times relative to their centre tc keep the normal equations well conditioned.
EventLineSolution FitEventLine(const std::vector<ContactEvent>& mocap, const std::vector<ContactEvent>& touch,
                               const std::vector<EventPair>& pairs, double touch_centre_s, const EventFitOptions& o,
                               bool with_drift, double d_fixed) {
  const double tc = touch_centre_s;
  const auto num_pairs = static_cast<Eigen::Index>(pairs.size());
  const int p_dim = with_drift ? 3 : 2;
  Eigen::MatrixXd x = Eigen::MatrixXd::Zero(num_pairs, p_dim);
  Eigen::VectorXd y(num_pairs);
  for (Eigen::Index i = 0; i < num_pairs; ++i) {
    const ContactEvent& te = touch[static_cast<std::size_t>(pairs[static_cast<std::size_t>(i)].touch)];
    const ContactEvent& me = mocap[static_cast<std::size_t>(pairs[static_cast<std::size_t>(i)].mocap)];
    x(i, te.begin ? 0 : 1) = 1.0;
    if (with_drift) x(i, 2) = te.time_s - tc;
    y[i] = me.time_s - (1 + (with_drift ? 0.0 : d_fixed)) * te.time_s;
  }
  EventLineSolution s;
  Eigen::VectorXd w = Eigen::VectorXd::Ones(num_pairs), beta = Eigen::VectorXd::Zero(p_dim);
  // The drift prior N(0, drift_prior_ppm^2) as a ridge term sigma^2 / prior^2 on d.
  const double prior = o.drift_prior_ppm * 1e-6;
  auto normal = [&](const Eigen::MatrixXd& xtw, double sd) {
    Eigen::MatrixXd a = xtw * x;
    if (with_drift && prior > 0) a(2, 2) += sd * sd / (prior * prior);
    return a;
  };
  s.sigma_s = 0.01;  // first scale guess (s): a 60 Hz log's edges alone are ~5 ms
  for (int it = 0; it < 30; ++it) {  // Huber IRLS, scale = 1.4826 MAD
    const Eigen::MatrixXd xtw = x.transpose() * w.asDiagonal();
    const Eigen::VectorXd next = normal(xtw, s.sigma_s).ldlt().solve(xtw * y);
    s.residual_s = y - x * next;
    std::vector<double> abs_r(static_cast<std::size_t>(num_pairs));
    for (Eigen::Index i = 0; i < num_pairs; ++i) abs_r[static_cast<std::size_t>(i)] = std::abs(s.residual_s[i]);
    s.sigma_s = std::max(1.4826 * Median(abs_r), 1e-5);
    const double k = o.huber_k * s.sigma_s;
    for (Eigen::Index i = 0; i < num_pairs; ++i) w[i] = std::abs(s.residual_s[i]) <= k ? 1.0 : k / std::abs(s.residual_s[i]);
    const bool converged = (next - beta).cwiseAbs().maxCoeff() < 1e-9;
    beta = next;
    if (converged && it > 0) break;
  }
  s.drift = with_drift ? beta[2] : d_fixed;
  const double shift = with_drift ? beta[2] * tc : 0.0;
  s.intercept_s[0] = beta[0] - shift;
  s.intercept_s[1] = beta[1] - shift;
  // Covariance s^2 (X'WX)^-1, s^2 the weighted residual variance; the offset is
  // (a_b + a_e) / 2 = (beta0 + beta1) / 2 - d tc.
  const Eigen::MatrixXd xtw = x.transpose() * w.asDiagonal();
  double ss = 0.0, sw = 0.0;
  for (Eigen::Index i = 0; i < num_pairs; ++i) ss += w[i] * s.residual_s[i] * s.residual_s[i], sw += w[i];
  const Eigen::MatrixXd bread = normal(xtw, s.sigma_s).inverse();
  Eigen::MatrixXd cov = ss / std::max(1.0, sw - p_dim) * bread;
  s.clusters = ApplyClusterRobustCovariance(touch, pairs, x, w, s.residual_s, bread, o.cluster_gap_s, &cov);
  Eigen::VectorXd g = Eigen::VectorXd::Zero(p_dim);
  g[0] = g[1] = 0.5;
  if (with_drift) g[2] = -tc;
  s.offset_se_s = std::sqrt(std::max(0.0, g.dot(cov * g)));
  s.drift_se = with_drift ? std::sqrt(std::max(0.0, cov(2, 2))) : 0.0;
  s.inliers = static_cast<int>((w.array() >= 1.0).count());
  return s;
}

// The pass's line: with a free drift when it is plausible and significant, else at drift0
// (implausible, or fit_drift off) or at no drift (not significant).
EventLineSolution FitPassLine(const std::vector<ContactEvent>& mocap, const std::vector<ContactEvent>& touch,
                              const std::vector<EventPair>& pairs, double touch_centre_s, double drift0_ppm,
                              const EventFitOptions& o, const std::string& context, EventClockFit* fit) {
  fit->drift_fitted = false;
  if (!o.fit_drift) return FitEventLine(mocap, touch, pairs, touch_centre_s, o, false, drift0_ppm * 1e-6);
  EventLineSolution line = FitEventLine(mocap, touch, pairs, touch_centre_s, o, true, 0.0);
  fit->line_drift_ppm = line.drift * 1e6;
  fit->drift_se_ppm = line.drift_se * 1e6;
  if (std::abs(line.drift * 1e6) > o.max_drift_ppm) {
    LogWarn("{}: event-fitted drift {:+.1f} ppm exceeds {:.0f} ppm; drift kept at {:+.1f} ppm", context,
            line.drift * 1e6, o.max_drift_ppm, drift0_ppm);
    return FitEventLine(mocap, touch, pairs, touch_centre_s, o, false, drift0_ppm * 1e-6);
  }
  if (!(std::abs(line.drift) > o.drift_significance * line.drift_se)) {
    // Indistinguishable from no drift: applying a noisy slope only adds its error
    // times the distance from the events' centre to the offset.
    return FitEventLine(mocap, touch, pairs, touch_centre_s, o, false, 0.0);
  }
  fit->drift_fitted = true;
  return line;
}

// The pass's standard error, scale and per-event residuals into the fit.
void RecordPass(const EventLineSolution& sol, const std::vector<ContactEvent>& touch,
                const std::vector<EventPair>& pairs, EventClockFit* fit) {
  const auto num_pairs = static_cast<Eigen::Index>(pairs.size());
  fit->offset_se_s = sol.offset_se_s;
  fit->robust_sigma_ms = sol.sigma_s * 1e3;
  fit->inliers = sol.inliers;
  fit->clusters = sol.clusters;
  fit->residual_ms.assign(static_cast<std::size_t>(num_pairs), 0.0);
  fit->touch_time_s.assign(static_cast<std::size_t>(num_pairs), 0.0);
  fit->residual_begin.assign(static_cast<std::size_t>(num_pairs), 0);
  for (Eigen::Index i = 0; i < num_pairs; ++i) {
    const ContactEvent& te = touch[static_cast<std::size_t>(pairs[static_cast<std::size_t>(i)].touch)];
    fit->residual_ms[static_cast<std::size_t>(i)] = sol.residual_s[i] * 1e3;
    fit->touch_time_s[static_cast<std::size_t>(i)] = te.time_s;
    fit->residual_begin[static_cast<std::size_t>(i)] = te.begin ? 1 : 0;
  }
}

}  // namespace

std::vector<ContactEvent> MocapContactEvents(const std::vector<double>& time_s, const Eigen::MatrixXd& height_cm,
                                             double threshold_cm, double hysteresis_cm, double min_contact_s) {
  std::vector<ContactEvent> out;
  const auto n = static_cast<Eigen::Index>(time_s.size());
  if (height_cm.rows() != n) return out;
  for (Eigen::Index f = 0; f < height_cm.cols(); ++f) {
    // Crossing of the threshold between frames i-1 and i (both known, on opposite sides).
    auto crossing = [&](Eigen::Index i) {
      const double a = height_cm(i - 1, f), b = height_cm(i, f);
      const double u = (a - threshold_cm) / (a - b);
      const double t0 = time_s[static_cast<std::size_t>(i - 1)], t1 = time_s[static_cast<std::size_t>(i)];
      return t0 + std::clamp(u, 0.0, 1.0) * (t1 - t0);
    };
    bool in = false, begin_known = false;
    double begin_t = 0.0, last_up_t = 0.0;
    bool last_up_known = false;
    for (Eigen::Index i = 0; i < n; ++i) {
      const double h = height_cm(i, f);
      if (!std::isfinite(h)) {
        // An unknown frame: the state cannot be followed; the next change is not timed.
        in = false;
        begin_known = false;
        last_up_known = false;
        while (i + 1 < n && !std::isfinite(height_cm(i + 1, f))) ++i;
        if (i + 1 < n) in = height_cm(i + 1, f) < threshold_cm;  // state right after the gap
        continue;
      }
      const bool prev_known = i > 0 && std::isfinite(height_cm(i - 1, f));
      if (!in) {
        if (h < threshold_cm) {
          in = true;
          begin_known = prev_known && height_cm(i - 1, f) >= threshold_cm;
          begin_t = begin_known ? crossing(i) : time_s[static_cast<std::size_t>(i)];
          last_up_known = false;
        }
        continue;
      }
      // In contact: remember the latest upward crossing of the threshold; the contact
      // ends when the height clears threshold + hysteresis.
      if (prev_known && height_cm(i - 1, f) < threshold_cm && h >= threshold_cm) {
        last_up_t = crossing(i);
        last_up_known = true;
      } else if (h < threshold_cm) {
        last_up_known = false;
      }
      if (h > threshold_cm + hysteresis_cm) {
        in = false;
        if (last_up_known && last_up_t - begin_t >= min_contact_s) {
          if (begin_known) out.push_back({begin_t, 0.0, true, static_cast<int>(f)});
          out.push_back({last_up_t, 0.0, false, static_cast<int>(f)});
        }
        begin_known = false;
        last_up_known = false;
      }
    }
    // A contact still open at the end of the recording has no observed lift-off; its
    // touch-down is still a valid event.
    if (in && begin_known && time_s.back() - begin_t >= min_contact_s) out.push_back({begin_t, 0.0, true, static_cast<int>(f)});
  }
  std::sort(out.begin(), out.end(), [](const ContactEvent& a, const ContactEvent& b) { return a.time_s < b.time_s; });
  return out;
}

std::vector<ContactEvent> RetimeMocapEvents(const std::vector<double>& time_s, const Eigen::MatrixXd& height_cm,
                                            const std::vector<ContactEvent>& events, double begin_shift_s,
                                            double end_shift_s, const RetimeOptions& o) {
  std::vector<ContactEvent> out;
  const auto n = static_cast<Eigen::Index>(time_s.size());
  if (n < 2 || height_cm.rows() != n) return out;
  // Frame index of a time (the grid need not be uniform).
  auto index_at = [&](double t) {
    return static_cast<Eigen::Index>(std::lower_bound(time_s.begin(), time_s.end(), t) - time_s.begin());
  };
  for (const ContactEvent& e : events) {
    if (e.source < 0 || e.source >= height_cm.cols()) continue;
    const Eigen::Index f = e.source;
    const double anchor = e.time_s - (e.begin ? begin_shift_s : end_shift_s);
    const double w0 = e.begin ? anchor + o.window_begin_s : anchor - o.window_end_s;
    const double w1 = e.begin ? anchor + o.window_end_s : anchor - o.window_begin_s;
    std::vector<double> rest;
    bool gap = false;
    for (Eigen::Index i = index_at(w0); i < n && time_s[static_cast<std::size_t>(i)] <= w1; ++i) {
      const double h = height_cm(i, f);
      if (!std::isfinite(h)) gap = true;
      else rest.push_back(h);
    }
    if (gap || rest.size() < 2) continue;
    const double level = Median(rest) + o.level_cm;
    // The crossing of `level` closest to the anchor (begin: falling, end: rising).
    double best = 0.0, best_d = o.search_s;
    bool found = false;
    for (Eigen::Index i = std::max<Eigen::Index>(1, index_at(anchor - o.search_s));
         i < n && time_s[static_cast<std::size_t>(i - 1)] <= anchor + o.search_s; ++i) {
      const double a = height_cm(i - 1, f), b = height_cm(i, f);
      if (!std::isfinite(a) || !std::isfinite(b)) continue;
      const bool cross = e.begin ? (a >= level && b < level) : (a < level && b >= level);
      if (!cross) continue;
      const double t0 = time_s[static_cast<std::size_t>(i - 1)], t1 = time_s[static_cast<std::size_t>(i)];
      const double t = t0 + std::clamp((a - level) / (a - b), 0.0, 1.0) * (t1 - t0);
      if (std::abs(t - anchor) < best_d) best = t, best_d = std::abs(t - anchor), found = true;
    }
    if (found) out.push_back({best, 0.0, e.begin, e.source});
  }
  std::sort(out.begin(), out.end(), [](const ContactEvent& a, const ContactEvent& b) { return a.time_s < b.time_s; });
  return out;
}

std::vector<ContactEvent> TouchContactEvents(const std::vector<double>& t,
                                             const std::vector<std::vector<int>>& ids) {
  std::vector<ContactEvent> out;
  const std::size_t n = std::min(t.size(), ids.size());
  // A log may hold no frames while nothing touches (a CSV of events): a neighbouring
  // frame farther than one typical period away bounds nothing, one period does.
  std::vector<double> gaps;
  for (std::size_t k = 1; k < n; ++k) gaps.push_back(t[k] - t[k - 1]);
  const double period = gaps.empty() ? 0.0 : Median(gaps);
  auto before = [&](std::size_t k) { return std::max(t[k - 1], t[k] - period); };
  auto after = [&](std::size_t k) { return k + 1 < n ? std::min(t[k + 1], t[k] + period) : t[k] + period; };
  std::map<int, std::size_t> open;  // ids alive in the previous frame -> their first frame
  for (std::size_t k = 0; k < n; ++k) {
    std::map<int, std::size_t> now;
    for (int id : ids[k]) {
      const auto it = open.find(id);
      now[id] = it != open.end() ? it->second : k;
    }
    for (const auto& [id, start] : open) {
      if (now.count(id) > 0) continue;
      // Lived in frames [start, k-1]: begin in (t[start-1], t[start]], end in [t[k-1], t[k]).
      if (start > 0) out.push_back({(before(start) + t[start]) / 2, (t[start] - before(start)) / 2, true, id});
      out.push_back({(t[k - 1] + after(k - 1)) / 2, (after(k - 1) - t[k - 1]) / 2, false, id});
    }
    open = std::move(now);
  }
  for (const auto& [id, start] : open)
    if (start > 0) out.push_back({(before(start) + t[start]) / 2, (t[start] - before(start)) / 2, true, id});
  std::sort(out.begin(), out.end(), [](const ContactEvent& a, const ContactEvent& b) { return a.time_s < b.time_s; });
  return out;
}

EventClockFit FitClockToEvents(const std::vector<ContactEvent>& mocap, const std::vector<ContactEvent>& touch,
                               double offset0_s, double drift0_ppm, const EventFitOptions& o, const std::string& context) {
  EventClockFit fit;
  fit.mocap_events = static_cast<int>(mocap.size());
  fit.touch_events = static_cast<int>(touch.size());
  fit.offset_s = offset0_s;
  fit.drift_ppm = drift0_ppm;
  fit.begin_intercept_s = fit.end_intercept_s = offset0_s;
  if (touch.empty() || mocap.empty()) return fit;
  const EventsByKind mocap_by_kind = MocapEventsByKind(mocap);
  // Touch times relative to their centre keep the normal equations well conditioned.
  double touch_centre_s = 0;
  for (const auto& e : touch) touch_centre_s += e.time_s;
  touch_centre_s /= static_cast<double>(touch.size());

  double intercept_s[2] = {offset0_s, offset0_s};  // begin, end at t_touch = 0
  double drift = drift0_ppm * 1e-6;
  for (int pass = 0; pass < o.passes; ++pass) {
    const double window = pass == 0 ? o.first_window_s : o.window_s;
    const std::vector<EventPair> pairs = MatchEvents(mocap, touch, mocap_by_kind, intercept_s, drift, window);
    int nb = 0, ne = 0;
    for (const EventPair& p : pairs) (touch[static_cast<std::size_t>(p.touch)].begin ? nb : ne)++;
    fit.matched_begins = nb;
    fit.matched_ends = ne;
    if (nb < o.min_events || ne < o.min_events) {
      LogWarn("{}: only {} touch-down and {} lift-off events matched within {:.0f} ms; clock not refined from events",
              context, nb, ne, window * 1e3);
      fit.ok = false;
      fit.offset_s = offset0_s;
      fit.drift_ppm = drift0_ppm;
      return fit;
    }
    const EventLineSolution sol = FitPassLine(mocap, touch, pairs, touch_centre_s, drift0_ppm, o, context, &fit);
    intercept_s[0] = sol.intercept_s[0];
    intercept_s[1] = sol.intercept_s[1];
    drift = sol.drift;
    RecordPass(sol, touch, pairs, &fit);
  }
  fit.ok = true;
  fit.begin_intercept_s = intercept_s[0];
  fit.end_intercept_s = intercept_s[1];
  fit.offset_s = (intercept_s[0] + intercept_s[1]) / 2;
  fit.drift_ppm = drift * 1e6;
  return fit;
}

}  // namespace handpose::sync
