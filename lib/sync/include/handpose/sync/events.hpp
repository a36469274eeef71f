// Clock refinement from individual contact transitions (docs/sync.md §4): touch-down and
// lift-off times of every finger in the mocap (fingertip height crossing a threshold,
// interpolated between frames) matched one-to-one with the touch log's contact begins and
// ends, then a robust line t_mocap = offset + (1 + drift_ppm·1e-6)·t_touch. Times in s.
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>

namespace handpose::sync {

struct ContactEvent {
  double time_s = 0.0;       // mocap: crossing time; touch: middle of the frame interval holding the change
  double half_width_s = 0.0; // touch: half that interval (the change lies anywhere in it); mocap: 0
  bool begin = true;         // touch-down (true) or lift-off
  int source = -1;           // mocap: finger; touch: contact id
};

// Per finger (column of height_cm, frames x fingers; NaN = unknown) the times at which the
// height falls below `threshold_cm` (begin) and rises above it again (end), linearly
// interpolated between the two frames around the crossing. A contact starts below the
// threshold and ends only once the height exceeds threshold + hysteresis (so noise at the
// threshold gives no flicker); the end time is still the crossing of the threshold itself.
// Crossings next to unknown frames are dropped (their timing is unknown), and so are
// contacts shorter than `min_contact_s`. Sorted by time.
std::vector<ContactEvent> MocapContactEvents(const std::vector<double>& time_s, const Eigen::MatrixXd& height_cm,
                                             double threshold_cm, double hysteresis_cm, double min_contact_s);

// Re-times mocap events against each fingertip's own resting height: the slowly varying
// error of a solved fingertip height (skin motion, solver error) shifts a fixed threshold's
// crossing by error / approach speed, but while the finger rests on the screen its
// measured height *is* that error. For each event, `anchor` = time_s - shift (shift =
// begin_shift_s or end_shift_s: where the event lies relative to the true transition,
// e.g. from a first event fit); the contact level = median height over
// [anchor + window_begin_s, anchor + window_end_s] (begins; mirrored before the anchor
// for ends); the new time = the crossing of level + `level_cm` nearest the anchor
// within +- search_s (interpolated). Events without a usable level or crossing are dropped.
struct RetimeOptions {
  double level_cm = 0.1;
  double window_begin_s = 0.008, window_end_s = 0.05;
  double search_s = 0.1;
};
std::vector<ContactEvent> RetimeMocapEvents(const std::vector<double>& time_s, const Eigen::MatrixXd& height_cm,
                                            const std::vector<ContactEvent>& events, double begin_shift_s,
                                            double end_shift_s, const RetimeOptions& options);

// Begins and ends of the touch log's contacts (a contact id's first and last frame). A
// begin lies between the previous frame and the first frame holding the contact, an end
// between its last frame and the next (a neighbour at most one typical frame period,
// the median interval, away: logs of events have no frames while nothing touches):
// time_s = the middle, half_width_s = half that interval. Contacts present in the first
// or last frame have no observed begin / end. Sorted by time.
std::vector<ContactEvent> TouchContactEvents(const std::vector<double>& frame_time_s,
                                             const std::vector<std::vector<int>>& contact_ids);

struct EventFitOptions {
  double first_window_s = 0.12;  // first matching: +- this around the coarse clock
  double window_s = 0.04;        // later passes: +- this around the fitted lines
  int passes = 4;                // match, fit, re-match...
  double huber_k = 1.5;          // Huber threshold in robust standard deviations
  bool fit_drift = true;
  double max_drift_ppm = 500.0;  // a larger fitted slope is refused (drift kept at the coarse value)
  // Prior sd of the drift (ppm; 0 = none): crystal clocks drift by tens of ppm, and a
  // short session cannot resolve that, so its slope is shrunk towards 0 instead of
  // being extrapolated to t_touch = 0 at full noise (a Gaussian prior, i.e. ridge).
  double drift_prior_ppm = 50.0;
  double drift_significance = 0.0;  // apply the fitted drift only beyond this many standard errors
  int min_events = 8;            // per kind (begin / end) matched, else no refinement
  double cluster_gap_s = 0.3;    // touch events closer than this share an error cluster (standard errors)
};

struct EventClockFit {
  bool ok = false;               // false: too few matched events (the coarse clock stands)
  double offset_s = 0.0;         // (begin_intercept_s + end_intercept_s) / 2
  double drift_ppm = 0.0;        // applied: line_drift_ppm when significant, else 0 (or the coarse value)
  double offset_se_s = 0.0;
  double line_drift_ppm = 0.0;   // slope of the fitted line, applied or not (0 without fit_drift)
  double drift_se_ppm = 0.0;     // its standard error (0 without fit_drift)
  bool drift_fitted = false;     // the line's drift is applied
  // Intercepts of begin and end events at t_touch = 0. A threshold above the contact
  // height crosses early at touch-down and late at lift-off; their difference is that
  // bias (twice it when approach and lift are equally fast), their mean the offset.
  double begin_intercept_s = 0.0, end_intercept_s = 0.0;
  int mocap_events = 0, touch_events = 0;
  int matched_begins = 0, matched_ends = 0;
  int inliers = 0;               // matched events with full Huber weight
  int clusters = 0;              // independent groups of events behind the standard errors
  double robust_sigma_ms = 0.0;  // 1.4826 MAD of the residuals
  std::vector<double> residual_ms, touch_time_s;  // per matched event (diagnostics)
  std::vector<char> residual_begin;
};

// Matches every touch event to the nearest unused mocap event of the same kind within the
// window around the current clock (greedy by distance: one-to-one), fits
//   m_j = a_kind + (1 + d)·t_j  (d = drift·1e-6; a_begin, a_end separate)
// by Huber IRLS, and repeats with the narrower window around the fitted lines.
// `offset0_s`, `drift0_ppm`: the coarse clock (drift0 is kept when fit_drift is false).
EventClockFit FitClockToEvents(const std::vector<ContactEvent>& mocap, const std::vector<ContactEvent>& touch,
                               double offset0_s, double drift0_ppm, const EventFitOptions& options,
                               const std::string& context);

}  // namespace handpose::sync
