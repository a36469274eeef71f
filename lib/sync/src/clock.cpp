#include "handpose/sync/clock.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include <fmt/format.h>

#include "handpose/core/error.hpp"
#include "handpose/core/logging.hpp"

namespace handpose::sync {
namespace {

std::int64_t Ticks(double t_s, double tick_s) { return static_cast<std::int64_t>(std::llround(t_s / tick_s)); }

void Push(CountSignal* s, std::int64_t b, std::int64_t e, int v) {
  if (e <= b) return;
  if (!s->empty() && s->back().end_ms == b && s->back().value == v) {
    s->back().end_ms = e;
    return;
  }
  s->push_back({b, e, v});
}

// Pairwise trapezoids accumulated as ramps: value and slope at the first offset,
// plus slope changes at later breakpoints.
class RampAccumulator {
 public:
  RampAccumulator(std::int64_t min_s, std::int64_t max_s)
      : min_(min_s), max_(max_s), d_(static_cast<std::size_t>(max_s - min_s + 1), 0) {}
  void Add(std::int64_t p, std::int64_t c) {
    if (p <= min_) {
      v0_ += c * (min_ - p);
      g0_ += c;
    } else if (p <= max_) {
      d_[static_cast<std::size_t>(p - min_)] += c;
    }
  }
  void AddOverlap(const CountSegment& a, const CountSegment& b) {
    const std::int64_t p1 = a.begin_ms - b.end_ms, p4 = a.end_ms - b.begin_ms;
    const std::int64_t q1 = a.begin_ms - b.begin_ms, q2 = a.end_ms - b.end_ms;
    Add(p1, 1);
    Add(std::min(q1, q2), -1);
    Add(std::max(q1, q2), -1);
    Add(p4, 1);
  }
  std::vector<std::int64_t> Values() const {
    std::vector<std::int64_t> out(d_.size());
    std::int64_t v = v0_, g = g0_;
    for (std::size_t i = 0; i < d_.size(); ++i) {
      g += d_[i];
      out[i] = v;
      v += g;
    }
    return out;
  }

 private:
  std::int64_t min_, max_;
  std::int64_t v0_ = 0, g0_ = 0;
  std::vector<std::int64_t> d_;
};

}  // namespace

double MismatchCurve::Fraction(int i) const {
  const auto o = overlap_ms[static_cast<std::size_t>(i)];
  return o > 0 ? static_cast<double>(mismatch_ms[static_cast<std::size_t>(i)]) / static_cast<double>(o) : 1.0;
}

CountSignal MakeCountSignal(const std::vector<double>& times_s, const std::vector<int>& counts, double time_scale,
                            double tick_s) {
  auto Ms = [tick_s](double t) { return Ticks(t, tick_s); };
  if (times_s.size() != counts.size())
    throw InputError(fmt::format("count signal: {} times but {} counts", times_s.size(), counts.size()));
  const std::size_t n = times_s.size();
  for (std::size_t i = 0; i < n; ++i) {
    if (!std::isfinite(times_s[i]))
      throw InputError::At("count signal", fmt::format("sample {}", i), "a finite time", "NaN/inf");
    if (i > 0 && !(times_s[i] > times_s[i - 1]))
      throw InputError::At("count signal", fmt::format("sample {}", i), "increasing times",
                           fmt::format("{:.6f} s after {:.6f} s", times_s[i], times_s[i - 1]));
  }
  CountSignal s;
  if (n == 0) return s;
  std::vector<double> gaps;
  for (std::size_t i = 1; i < n; ++i) gaps.push_back((times_s[i] - times_s[i - 1]) * time_scale);
  double period = 0.01;
  if (!gaps.empty()) {
    std::nth_element(gaps.begin(), gaps.begin() + static_cast<std::ptrdiff_t>(gaps.size() / 2), gaps.end());
    period = gaps[gaps.size() / 2];
  }
  auto begin_of = [&](std::size_t i) {
    const double t = times_s[i] * time_scale;
    const double back = i == 0 ? period / 2 : std::min(period, t - times_s[i - 1] * time_scale) / 2;
    return Ms(t - back);
  };
  std::int64_t b = begin_of(0);
  for (std::size_t i = 0; i < n; ++i) {
    const std::int64_t e = i + 1 < n ? begin_of(i + 1) : Ms(times_s[i] * time_scale + period / 2);
    Push(&s, b, e, counts[i] < 0 ? -1 : counts[i]);
    b = std::max(b, e);
  }
  return s;
}

MismatchCurve ComputeMismatchCurve(const CountSignal& mocap, const CountSignal& touch, std::int64_t min_offset_ms,
                                   std::int64_t max_offset_ms) {
  MismatchCurve c;
  c.first_offset_ms = min_offset_ms;
  if (max_offset_ms < min_offset_ms) return c;
  RampAccumulator overlap(min_offset_ms, max_offset_ms), mismatch(min_offset_ms, max_offset_ms);
  std::size_t first = 0;
  for (const CountSegment& a : mocap) {
    if (a.value < 0) continue;
    // Touch segments that overlap `a` for some offset: b.end + max > a.begin and b.begin + min < a.end.
    while (first < touch.size() && touch[first].end_ms + max_offset_ms <= a.begin_ms) ++first;
    for (std::size_t j = first; j < touch.size() && touch[j].begin_ms + min_offset_ms < a.end_ms; ++j) {
      const CountSegment& b = touch[j];
      if (b.value < 0) continue;
      overlap.AddOverlap(a, b);
      if (a.value != b.value) mismatch.AddOverlap(a, b);
    }
  }
  c.overlap_ms = overlap.Values();
  c.mismatch_ms = mismatch.Values();
  return c;
}

MismatchCurve ComputeMismatchCurveBruteForce(const CountSignal& mocap, const CountSignal& touch,
                                             std::int64_t min_offset_ms, std::int64_t max_offset_ms) {
  MismatchCurve c;
  c.first_offset_ms = min_offset_ms;
  if (mocap.empty() || touch.empty() || max_offset_ms < min_offset_ms) {
    c.mismatch_ms.assign(static_cast<std::size_t>(std::max<std::int64_t>(0, max_offset_ms - min_offset_ms + 1)), 0);
    c.overlap_ms = c.mismatch_ms;
    return c;
  }
  auto dense = [](const CountSignal& s, std::int64_t* origin) {
    *origin = s.front().begin_ms;
    std::vector<int> v(static_cast<std::size_t>(s.back().end_ms - s.front().begin_ms), -1);
    for (const auto& seg : s)
      for (std::int64_t t = seg.begin_ms; t < seg.end_ms; ++t) v[static_cast<std::size_t>(t - *origin)] = seg.value;
    return v;
  };
  std::int64_t ma = 0, tb = 0;
  const std::vector<int> a = dense(mocap, &ma), b = dense(touch, &tb);
  for (std::int64_t s = min_offset_ms; s <= max_offset_ms; ++s) {
    std::int64_t mis = 0, ov = 0;
    for (std::size_t k = 0; k < b.size(); ++k) {
      const std::int64_t t = tb + static_cast<std::int64_t>(k) + s;  // mocap time of touch ms k
      if (t < ma || t >= ma + static_cast<std::int64_t>(a.size())) continue;
      const int va = a[static_cast<std::size_t>(t - ma)], vb = b[k];
      if (va < 0 || vb < 0) continue;
      ++ov;
      mis += va != vb;
    }
    c.overlap_ms.push_back(ov);
    c.mismatch_ms.push_back(mis);
  }
  return c;
}

OffsetEstimate SearchOffset(const CountSignal& mocap, const CountSignal& touch, const OffsetOptions& o,
                            const std::string& context) {
  OffsetEstimate e;
  auto Ms = [&o](double t) { return Ticks(t, o.tick_s); };
  const double tick = o.tick_s;
  const std::int64_t lo = Ms(o.center_s - o.max_offset_s), hi = Ms(o.center_s + o.max_offset_s);
  e.curve = ComputeMismatchCurve(mocap, touch, lo, hi);
  const std::int64_t min_overlap = Ms(o.min_overlap_s);
  int best = -1;
  double best_f = 2.0;
  std::int64_t max_overlap = 0;
  for (int i = 0; i < e.curve.size(); ++i) {
    const std::int64_t ov = e.curve.overlap_ms[static_cast<std::size_t>(i)];
    max_overlap = std::max(max_overlap, ov);
    if (ov < min_overlap) continue;
    const double f = e.curve.Fraction(i);
    if (f < best_f) {
      best_f = f;
      best = i;
    }
  }
  if (best < 0)
    throw InputError::At(context, "clock offset search",
                         fmt::format("the touch log and the motion capture to overlap by at least {:.1f} s for some "
                                     "offset in [{:+.3f}, {:+.3f}] s",
                                     o.min_overlap_s, lo * tick, hi * tick),
                         fmt::format("at most {:.3f} s of overlap (the logs do not overlap)", max_overlap * tick));
  constexpr double kTie = 1e-12;
  int run_lo = best, run_hi = best;
  auto tied = [&](int i) {
    return e.curve.overlap_ms[static_cast<std::size_t>(i)] >= min_overlap && e.curve.Fraction(i) <= best_f + kTie;
  };
  while (run_lo > 0 && tied(run_lo - 1)) --run_lo;
  while (run_hi + 1 < e.curve.size() && tied(run_hi + 1)) ++run_hi;
  e.argmin_offset_s = (static_cast<double>(lo + run_lo) + static_cast<double>(lo + run_hi)) / 2.0 * tick;
  {
    const int mid = (run_lo + run_hi) / 2, ref = static_cast<int>(Ms(o.basin_reference_s));
    double sum = 0;
    int cnt = 0;
    for (int i : {mid - ref, mid + ref})
      if (i >= 0 && i < e.curve.size() && e.curve.overlap_ms[static_cast<std::size_t>(i)] >= min_overlap) sum += e.curve.Fraction(i), ++cnt;
    const double level = cnt > 0 ? best_f + o.basin_level * (sum / cnt - best_f) : best_f;
    auto below = [&](int i) {
      return e.curve.overlap_ms[static_cast<std::size_t>(i)] >= min_overlap && e.curve.Fraction(i) <= level + kTie;
    };
    int a = run_lo, b = run_hi;
    while (a > 0 && below(a - 1)) --a;
    while (b + 1 < e.curve.size() && below(b + 1)) ++b;
    e.offset_s = (static_cast<double>(lo + a) + static_cast<double>(lo + b)) / 2.0 * tick;
  }
  e.plateau_ms = run_hi - run_lo + 1;
  e.mismatch_minimum = best_f;
  e.overlap_s = static_cast<double>(e.curve.overlap_ms[static_cast<std::size_t>(best)]) * tick;
  const std::int64_t basin = Ms(o.basin_halfwidth_s);
  double second = 2.0;
  int second_i = -1;
  for (int i = 0; i < e.curve.size(); ++i) {
    if (e.curve.overlap_ms[static_cast<std::size_t>(i)] < min_overlap) continue;
    if (i >= run_lo - basin && i <= run_hi + basin) continue;
    const double f = e.curve.Fraction(i);
    if (f < second) {
      second = f;
      second_i = i;
    }
  }
  if (second_i >= 0) {
    e.margin = second - best_f;
    e.second_offset_s = static_cast<double>(lo + second_i) * tick;
  } else {
    e.margin = 1.0 - best_f;  // nothing outside the basin: measured against total mismatch
    e.second_offset_s = e.offset_s;
  }
  if (e.margin < o.min_margin)
    throw InputError::At(context, "clock offset search",
                         fmt::format("an unambiguous minimum (margin to the second-best basin >= {:.3f})", o.min_margin),
                         fmt::format("mismatch {:.4f} at {:+.3f} s and {:.4f} at {:+.3f} s (margin {:.4f}): the offset "
                                     "is ambiguous. To decide: a longer overlap of the two logs (now {:.1f} s at the "
                                     "minimum), or a search window that holds only the right candidate ([sync] "
                                     "max_offset_s in the session descriptor, now {:.1f} s around {:+.3f} s){}",
                                     best_f, e.offset_s, second, e.second_offset_s, e.margin, e.overlap_s,
                                     o.max_offset_s, o.center_s,
                                     best_f > 0.3 ? fmt::format("; a mismatch of {:.2f} even at the best offset means "
                                                                "the two contact signals disagree: check the tablet "
                                                                "pose (give [tablet] in the descriptor) and the "
                                                                "contact height",
                                                                best_f)
                                                  : std::string()));
  return e;
}

ClockFit FitClock(const std::vector<double>& mocap_time_s, const std::vector<int>& mocap_count,
                  const std::vector<double>& touch_time_s, const std::vector<int>& touch_count,
                  const OffsetOptions& offset_options, bool fit_drift, const DriftOptions& d, const std::string& context) {
  ClockFit fit;
  const CountSignal mocap = MakeCountSignal(mocap_time_s, mocap_count);
  const CountSignal touch = MakeCountSignal(touch_time_s, touch_count);
  fit.global = SearchOffset(mocap, touch, offset_options, context);
  fit.offset_s = fit.global.offset_s;
  fit.mismatch_minimum = fit.global.mismatch_minimum;
  const CountSignal fine_mocap = MakeCountSignal(mocap_time_s, mocap_count, 1.0, d.refine_tick_s);
  auto final_search = [&](double ppm, double center) {
    OffsetOptions ro = offset_options;
    ro.center_s = center;
    ro.max_offset_s = d.refine_offset_s;
    ro.min_margin = 0.0;
    ro.basin_halfwidth_s = d.refine_offset_s;
    ro.tick_s = d.refine_tick_s;
    const OffsetEstimate re =
        SearchOffset(fine_mocap, MakeCountSignal(touch_time_s, touch_count, 1.0 + ppm * 1e-6, d.refine_tick_s), ro, context);
    fit.drift_ppm = ppm;
    fit.offset_s = re.offset_s;
    fit.mismatch_minimum = re.mismatch_minimum;
  };
  if (!fit_drift || touch_time_s.empty()) {
    final_search(0.0, fit.global.offset_s);
    return fit;
  }

  // Local offsets in touch-clock windows (mocap time = offset + touch time locally).
  const double t0 = touch_time_s.front(), t1 = touch_time_s.back();
  const int windows = static_cast<int>(std::floor((t1 - t0) / d.window_s));
  std::vector<double> xs, ys;
  for (int w = 0; w < windows; ++w) {
    const double a = t0 + w * d.window_s, b = a + d.window_s;
    std::vector<double> tt;
    std::vector<int> cc;
    int changes = 0;
    for (std::size_t k = 0; k < touch_time_s.size(); ++k) {
      if (touch_time_s[k] < a || touch_time_s[k] >= b) continue;
      if (!cc.empty() && cc.back() != touch_count[k]) ++changes;
      tt.push_back(touch_time_s[k]);
      cc.push_back(touch_count[k]);
    }
    if (changes < 8) continue;
    OffsetOptions lo = offset_options;
    lo.center_s = fit.global.offset_s;
    lo.max_offset_s = d.local_search_s;
    lo.min_overlap_s = 0.9 * d.window_s;
    lo.min_margin = 0.0;
    lo.basin_halfwidth_s = d.local_search_s;
    lo.tick_s = d.refine_tick_s;
    try {
      const OffsetEstimate le = SearchOffset(fine_mocap, MakeCountSignal(tt, cc, 1.0, d.refine_tick_s), lo, context);
      if (std::abs(le.offset_s - lo.center_s) >= d.local_search_s - 1e-3) continue;  // at the edge: unreliable
      xs.push_back((a + b) / 2);
      ys.push_back(le.offset_s);
    } catch (const InputError&) {
      continue;  // window outside the mocap
    }
  }
  fit.window_center_s = xs;
  fit.window_offset_s = ys;
  if (xs.size() < static_cast<std::size_t>(d.min_windows)) {
    LogWarn("{}: only {} usable drift windows of {:.0f} s; clock drift not fitted", context, xs.size(), d.window_s);
    final_search(0.0, fit.global.offset_s);
    return fit;
  }
  // Least-squares line, then once more without points beyond 3 robust sigmas.
  std::vector<bool> use(xs.size(), true);
  double slope = 0.0, icpt = ys.front();
  for (int pass = 0; pass < 2; ++pass) {
    double sx = 0, sy = 0, sxx = 0, sxy = 0, n = 0;
    for (std::size_t i = 0; i < xs.size(); ++i) {
      if (!use[i]) continue;
      sx += xs[i], sy += ys[i], sxx += xs[i] * xs[i], sxy += xs[i] * ys[i], n += 1;
    }
    const double den = n * sxx - sx * sx;
    if (n < 3 || den <= 0) break;
    slope = (n * sxy - sx * sy) / den;
    icpt = (sy - slope * sx) / n;
    std::vector<double> res;
    for (std::size_t i = 0; i < xs.size(); ++i) res.push_back(std::abs(ys[i] - icpt - slope * xs[i]));
    std::vector<double> sorted = res;
    std::nth_element(sorted.begin(), sorted.begin() + static_cast<std::ptrdiff_t>(sorted.size() / 2), sorted.end());
    const double cut = std::max(0.005, 3.0 * 1.4826 * sorted[sorted.size() / 2]);
    for (std::size_t i = 0; i < xs.size(); ++i) use[i] = res[i] <= cut;
  }
  fit.windows_used = static_cast<int>(std::count(use.begin(), use.end(), true));
  double mx = 0, n_used = 0;
  for (std::size_t i = 0; i < xs.size(); ++i)
    if (use[i]) mx += xs[i], n_used += 1;
  mx /= n_used;
  double sxx = 0, ss = 0, sy = 0;
  for (std::size_t i = 0; i < xs.size(); ++i) {
    if (!use[i]) continue;
    sxx += (xs[i] - mx) * (xs[i] - mx);
    ss += std::pow(ys[i] - icpt - slope * xs[i], 2);
    sy += ys[i];
  }
  fit.drift_se_ppm = n_used > 2 && sxx > 0 ? std::sqrt(ss / (n_used - 2) / sxx) * 1e6 : std::numeric_limits<double>::infinity();
  double line_ppm = slope * 1e6;
  fit.line_drift_ppm = line_ppm;
  if (std::abs(line_ppm) > d.max_drift_ppm) {
    LogWarn("{}: fitted drift {:.1f} ppm exceeds {:.0f} ppm; clock drift not applied", context, line_ppm, d.max_drift_ppm);
    line_ppm = 0.0;
    icpt = fit.global.offset_s;
  } else if (!(std::abs(line_ppm) > d.significance * fit.drift_se_ppm)) {
    // Indistinguishable from no drift: a noisy slope would only move the offset.
    LogInfo("{}: drift {:+.1f} ppm is within {:.0f} standard errors ({:.1f} ppm) of 0; not applied", context, line_ppm,
            d.significance, fit.drift_se_ppm);
    line_ppm = 0.0;
    icpt = sy / n_used;
  }

  // Final search with the drift applied, near the line's intercept.
  final_search(line_ppm, icpt);
  return fit;
}

}  // namespace handpose::sync
