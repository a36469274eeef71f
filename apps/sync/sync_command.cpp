#include "sync_command.hpp"

#include <cstdarg>
#include <cstdio>
#include <memory>
#include <string>

#include "handpose/core/error.hpp"
#include "handpose/sync/session_sync.hpp"

namespace handpose::apps {
namespace {

// The human-readable summary goes to stderr (stdout carries only the --json object,
// docs/cli.md); --quiet silences it with the other informational output.
[[gnu::format(printf, 2, 3)]] void HumanSummary(bool quiet, const char* format, ...) {
  if (quiet) return;
  va_list args;
  va_start(args, format);
  std::vfprintf(stderr, format, args);
  va_end(args);
}

struct Options {
  std::string session;
  std::string out;
  std::string marker_map;
  double min_margin = 0.02;
  double basin_s = 0.5;
  double drift_window_s = 20.0;
  double drift_significance = 3.0;
  double drift_prior_ppm = 50.0;
  bool fixed_threshold = false;
  bool no_event_refinement = false;
  double event_threshold_mm = 0.0;
  bool no_trajectory_refinement = false;
  bool trajectory_posed_tips = false;
  bool trajectory_common_offset = false;
  double trajectory_speed_cm_s = 1.0;
  int trajectory_velocity_reach = 8;
  bool no_segment_offsets = false;
};

void Run(const Options& o, cli::RunContext& ctx) {
  const sync::SessionDescriptor d = sync::ReadSessionDescriptor(o.session);
  sync::SyncOptions so;
  so.min_margin = o.min_margin;
  so.basin_halfwidth_s = o.basin_s;
  so.drift.window_s = o.drift_window_s;
  so.drift.significance = o.drift_significance;
  so.events.drift_prior_ppm = o.drift_prior_ppm;
  so.match_contact_time = !o.fixed_threshold;
  so.refine_events = !o.no_event_refinement;
  so.event_threshold_mm = o.event_threshold_mm;
  so.refine_trajectories = !o.no_trajectory_refinement;
  so.trajectory_tip_markers = !o.trajectory_posed_tips;
  so.trajectory.per_finger_offsets = !o.trajectory_common_offset;
  so.trajectory.moving_speed_cm_s = o.trajectory_speed_cm_s;
  so.trajectory.velocity_reach_frames = o.trajectory_velocity_reach;
  so.trajectory.segment_offsets = !o.no_segment_offsets;
  so.marker_map = o.marker_map;
  so.seed = ctx.common().seed;
  const sync::SyncResult r = sync::SynchronizeSession(d, so);
  Provenance p = ctx.MakeProvenance();
  for (const auto& f : r.inputs) p.AddInput(f);
  sync::WriteSyncedSession(o.out, d, r, p);
  const bool quiet = ctx.common().quiet;
  HumanSummary(quiet, "%s: offset %+.4f s, drift %+.2f ppm (line %+.2f +- %.2f), mismatch minimum %.4f, margin to the "
              "second-best basin %.4f (at %+.3f s)\n",
              d.name.c_str(), r.clock.offset_s, r.clock.drift_ppm, r.clock.line_drift_ppm, r.clock.drift_se_ppm,
              r.clock.mismatch_minimum, r.clock.global.margin, r.clock.global.second_offset_s);
  if (r.events.ok)
    HumanSummary(quiet, "%s: from %d touch-down and %d lift-off events (threshold %.2f mm): offset %+.5f +- %.5f s, drift %+.2f "
                "+- %.2f ppm%s, residual sigma %.2f ms, begin-end intercepts %+.2f ms\n",
                d.name.c_str(), r.events.matched_begins, r.events.matched_ends, r.event_threshold_mm, r.events.offset_s,
                r.events.offset_se_s, r.events.line_drift_ppm, r.events.drift_se_ppm, r.events.drift_fitted ? "" : " (not applied)",
                r.events.robust_sigma_ms, (r.events.begin_intercept_s - r.events.end_intercept_s) * 1e3);
  if (r.trajectory.ok)
    HumanSummary(quiet, "%s: from the paths of %d moving of %d touch samples (%d clusters): offset %+.5f +- %.5f s, drift %+.2f "
                "+- %.2f ppm, residual sigma %.2f mm\n",
                d.name.c_str(), r.trajectory.moving_samples, r.trajectory.used_samples, r.trajectory.clusters,
                r.trajectory.offset_s, r.trajectory.offset_se_s, r.trajectory.drift_ppm, r.trajectory.drift_se_ppm,
                r.trajectory.robust_sigma_mm);
  else if (so.refine_trajectories)
    HumanSummary(quiet, "%s: no trajectory refinement (%s)\n", d.name.c_str(), r.trajectory.reason.c_str());
  HumanSummary(quiet, "%s: final clock from the %s fit\n", d.name.c_str(), r.clock_source.c_str());
  HumanSummary(quiet, "%s: %zu frames written (%d outside the mocap, %d next to invalid mocap frames, %d outside the trials), "
              "%zu trials (%s), label agreement %.4f, tablet %s\n",
              d.name.c_str(), r.time_s.size(), r.frames_outside, r.frames_dropped_invalid, r.frames_outside_trials,
              r.trials.names.size(), r.trials.source.c_str(), r.labels.agreement, r.tablet_source.c_str());
  auto& s = ctx.summary();
  s["session"] = d.name;
  s["offset_s"] = r.clock.offset_s;
  s["drift_ppm"] = r.clock.drift_ppm;
  // The clock where the data are: offset and drift errors nearly uncorrelated there (docs/sync.md).
  s["reference_touch_time_s"] = r.reference_touch_time_s;
  s["reference_offset_s"] = r.reference_offset_s;
  s["reference_offset_se_s"] = r.reference_offset_se_s;
  s["drift_line_ppm"] = r.clock.line_drift_ppm;
  s["drift_se_ppm"] = r.clock.drift_se_ppm;
  // The final clock's standard error (trajectory fit when it stands, else the event fit).
  if (r.trajectory.ok) s["offset_se_s"] = r.trajectory.offset_se_s;
  else if (r.events.ok) s["offset_se_s"] = r.events.offset_se_s;
  s["event_refinement"] = r.events.ok;
  s["clock_source"] = r.clock_source;
  s["trajectory_refinement"] = r.trajectory.ok;
  if (r.trajectory.ok) {
    s["trajectory_offset_se_s"] = r.trajectory.offset_se_s;
    s["trajectory_moving_samples"] = r.trajectory.moving_samples;
  }
  s["trials"] = r.trials.names.size();
  s["trial_source"] = r.trials.source;
  s["frames_outside_trials"] = r.frames_outside_trials;
  s["events_matched"] = r.events.matched_begins + r.events.matched_ends;
  s["mismatch_minimum"] = r.clock.mismatch_minimum;  // not "_min": that suffix means minutes here
  s["margin"] = r.clock.global.margin;
  s["second_best_offset_s"] = r.clock.global.second_offset_s;
  s["contact_threshold_mm"] = r.contact_threshold_mm;
  s["tablet_source"] = r.tablet_source;
  s["pose_source"] = r.pose_source;
  s["frames"] = r.time_s.size();
  s["frames_outside_mocap"] = r.frames_outside;
  s["frames_dropped_invalid_mocap"] = r.frames_dropped_invalid;
  s["label_agreement"] = r.labels.agreement;
  s["stable_contacts"] = r.labels.stable_contacts;
  s["mean_label_distance_mm"] = r.labels.mean_distance_mm;
  ctx.AddOutput("session", o.out);
}

}  // namespace

cli::CommandSpec SyncCommand() {
  auto options = std::make_shared<Options>();
  cli::CommandSpec spec;
  spec.name = "handpose-sync";
  spec.summary = "Synchronize a motion capture with a tablet's touch log into a handpose.session file.";
  spec.description =
      "Reads a session descriptor (docs/session-descriptor.md), finds the touch-log clock's offset and drift "
      "against the mocap from the contact counts of both devices (1 ms grid), labels every touch with its "
      "finger, interpolates the hand pose to the touch frames in the tablet frame and writes the session "
      "(docs/data-format.md). Refuses logs that do not overlap and ambiguous offsets. Method: docs/sync.md.";
  spec.example = "handpose-sync data/synth/train --out data/train.h5 --json";
  spec.add_options = [options](CLI::App& app) {
    app.add_option("session", options->session, "Session folder or its session.toml")->required();
    app.add_option("--out", options->out, "Output handpose.session file (.h5)")->required();
    app.add_option("--marker-map", options->marker_map,
                   "Marker map TOML (configs/markers/) for fitting the hand model to markers")
        ->check(cli::ExistingPath());
    app.add_option("--min-margin", options->min_margin, "Refuse when the second-best basin is closer than this")
        ->capture_default_str();
    app.add_option("--basin-s", options->basin_s, "Half-width of the minimum's basin (s)")->capture_default_str();
    app.add_option("--drift-window-s", options->drift_window_s, "Window length of the drift fit (s)")
        ->capture_default_str();
    app.add_option("--drift-prior-ppm", options->drift_prior_ppm,
                   "Prior standard deviation of the clock drift in the event fit (0: none)")
        ->capture_default_str();
    app.add_option("--drift-significance", options->drift_significance,
                   "Apply the contact-count windows' drift only beyond this many standard errors (fallback)")
        ->capture_default_str();
    app.add_option("--event-threshold-mm", options->event_threshold_mm,
                   "Fingertip height of the contact transitions in the final clock fit (0: the search's threshold)")
        ->capture_default_str();
    app.add_flag("--no-event-refinement", options->no_event_refinement,
                 "Keep the contact-count clock (no fit to individual touch-downs and lift-offs)");
    app.add_flag("--no-trajectory-refinement", options->no_trajectory_refinement,
                 "Keep the event (or count) clock: no fit of the touch paths to the fingertip paths");
    app.add_flag("--trajectory-posed-tips", options->trajectory_posed_tips,
                 "Trajectory fit on the posed fingertips even where the recording has fingertip markers");
    app.add_flag("--trajectory-common-offset", options->trajectory_common_offset,
                 "One touch-to-fingertip translation for all fingers in the trajectory fit (default: one per finger)");
    app.add_option("--trajectory-speed-cm-s", options->trajectory_speed_cm_s,
                   "Fingertip speed above which a touch sample counts as moving")
        ->capture_default_str();
    app.add_option("--trajectory-velocity-reach", options->trajectory_velocity_reach,
                   "Frames k of the trajectory fit's velocity chord (p[i+1+k] - p[i-k]), k >= 2")
        ->capture_default_str();
    app.add_flag("--trajectory-no-segment-offsets", options->no_segment_offsets,
                 "No per-finger offset in the distal segment's frame in the trajectory fit");
    app.add_flag("--fixed-threshold", options->fixed_threshold,
                 "Search the offset with contact_height_mm only (no contact-time matching)");
  };
  spec.run = [options](cli::RunContext& ctx) {
    cli::CheckOutputFile(options->out);
    Run(*options, ctx);
  };
  return spec;
}

}  // namespace handpose::apps
