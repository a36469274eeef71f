// Clock alignment of two contact-count signals (thesis §4.4): the mocap's
// fingertips-below-threshold count and the touch log's contact count, both on a
// 1 ms grid, compared over a window of clock offsets; then a linear drift.
// Clock model (docs/session-descriptor.md): t_mocap = offset_s + (1 + drift_ppm·1e-6)·t_touch.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace handpose::sync {

// A piecewise-constant count on an integer grid of ticks (1 ms unless a refinement
// asks for finer): [begin_ms, end_ms) holds `value` (the names say ms for the default
// tick); value -1 = unknown (excluded from the comparison). Sorted, disjoint.
struct CountSegment {
  std::int64_t begin_ms = 0;
  std::int64_t end_ms = 0;
  int value = 0;
};
using CountSignal = std::vector<CountSegment>;

// Samples at increasing times (s) with counts (-1 = unknown). Each sample holds from
// half a typical sampling period (the median interval) before it, or half the gap to
// the previous sample when shorter, until the next sample takes over; the last holds
// half a period. `time_scale` multiplies every time first (1 + drift·1e-6).
// Throws InputError when times are not finite or not increasing.
CountSignal MakeCountSignal(const std::vector<double>& times_s, const std::vector<int>& counts,
                            double time_scale = 1.0, double tick_s = 0.001);

// mismatch_ms[i] / overlap_ms[i] for the touch signal shifted by first_offset_ms + i:
// milliseconds where both are known and differ / where both are known.
struct MismatchCurve {
  std::int64_t first_offset_ms = 0;
  std::vector<std::int64_t> mismatch_ms;
  std::vector<std::int64_t> overlap_ms;
  int size() const { return static_cast<int>(mismatch_ms.size()); }
  double Fraction(int i) const;  // 1 when there is no overlap
};

// Exact curve from the segments' pairwise trapezoids (cost ~ segment pairs within
// the window, independent of its length in ms).
MismatchCurve ComputeMismatchCurve(const CountSignal& mocap, const CountSignal& touch, std::int64_t min_offset_ms,
                                   std::int64_t max_offset_ms);
// The same by direct comparison at every offset and every millisecond (reference).
MismatchCurve ComputeMismatchCurveBruteForce(const CountSignal& mocap, const CountSignal& touch,
                                             std::int64_t min_offset_ms, std::int64_t max_offset_ms);

struct OffsetOptions {
  double max_offset_s = 30.0;    // search [-max, +max] (plus `center_s`)
  double center_s = 0.0;
  double min_overlap_s = 10.0;   // offsets with less overlap are not candidates
  double basin_halfwidth_s = 0.5;  // the "second best" is the best value farther than this
  double min_margin = 0.02;      // refuse when second best - best is below this
  double tick_s = 0.001;         // grid of the signals and offsets
  // The estimate is the middle of the basin's sublevel set at min + basin_level *
  // (mean mismatch at +-basin_reference_s from the minimum - min): every contact edge
  // contributes, where the run of exactly minimal offsets is set by the extreme ones.
  double basin_level = 0.3;
  double basin_reference_s = 0.1;
};

struct OffsetEstimate {
  double offset_s = 0.0;       // basin centre (OffsetOptions::basin_level)
  double argmin_offset_s = 0.0;  // middle of the run of minimal offsets
  double mismatch_minimum = 1.0;  // the curve's minimum: fraction of overlap ms with different counts
  double margin = 0.0;         // best fraction outside the basin minus mismatch_minimum
  double second_offset_s = 0.0;
  int plateau_ms = 1;          // length of the run of minimal offsets
  double overlap_s = 0.0;
  MismatchCurve curve;
};

// Minimises the mismatch over the window. Throws InputError (naming `context`) when no
// offset gives min_overlap_s of overlap, or when the margin is below min_margin.
OffsetEstimate SearchOffset(const CountSignal& mocap, const CountSignal& touch, const OffsetOptions& options,
                            const std::string& context);

struct DriftOptions {
  double window_s = 20.0;      // touch-clock windows whose local offsets are fitted by a line
  double local_search_s = 0.3; // each window searches +- this around the global offset
  double max_drift_ppm = 200.0;
  double refine_offset_s = 0.15; // final search +- this around the line, drift applied
  double refine_tick_s = 0.0001; // grid of the windows' and the final search
  int min_windows = 6;         // fewer usable windows: no drift (its standard error is unreliable)
  double significance = 3.0;   // apply the drift only when |slope| > this many standard errors
};

struct ClockFit {
  double offset_s = 0.0;
  double drift_ppm = 0.0;      // applied drift (0 when not significant)
  double line_drift_ppm = 0.0; // slope of the window line, applied or not
  double drift_se_ppm = 0.0;   // its standard error (inf with < 3 windows)
  double mismatch_minimum = 1.0;  // the mismatch at the final (offset, drift)
  OffsetEstimate global;      // the drift-free search
  std::vector<double> window_center_s, window_offset_s;  // local offsets (touch clock)
  int windows_used = 0;
};

// Drift-free search (1 ms grid, full window); then (fit_drift) basin centres of
// touch-clock windows, a robust line through them (slope = drift), and a final
// search near the line's intercept with the drift applied. Throws like SearchOffset.
ClockFit FitClock(const std::vector<double>& mocap_time_s, const std::vector<int>& mocap_count,
                  const std::vector<double>& touch_time_s, const std::vector<int>& touch_count,
                  const OffsetOptions& offset_options, bool fit_drift, const DriftOptions& drift_options,
                  const std::string& context);

}  // namespace handpose::sync
