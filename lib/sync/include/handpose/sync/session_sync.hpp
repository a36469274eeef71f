// handpose-sync's pipeline (thesis §4.4, docs/sync.md): contacts from the mocap
// (fingertip height over the tablet), the clock offset and drift from the contact
// counts, finger labels for the touches, poses interpolated to the touch frames in
// the tablet frame, and the `handpose.session` file (docs/data-format.md).
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "handpose/core/provenance.hpp"
#include "handpose/sync/clock.hpp"
#include "handpose/sync/descriptor.hpp"
#include "handpose/sync/events.hpp"
#include "handpose/sync/marker_fit.hpp"
#include "handpose/sync/tablet.hpp"
#include "handpose/sync/trajectory.hpp"
#include "handpose/sync/trials.hpp"

namespace handpose::sync {

struct SyncOptions {
  double basin_halfwidth_s = 0.5;
  double min_margin = 0.02;
  DriftOptions drift;
  double plane_inlier_mm = 3.0;
  // Offset search on the contact time-matched threshold (docs/sync.md) instead of
  // contact_height_mm alone.
  bool match_contact_time = true;
  // Final clock from individual contact transitions (events.hpp) after the count search.
  bool refine_events = true;
  EventFitOptions events;
  double event_threshold_mm = 0.0;   // <= 0: the offset search's threshold
  double event_hysteresis_mm = 1.0;
  double event_min_contact_s = 0.03;
  bool event_local_level = true;     // RetimeMocapEvents after a first event fit
  RetimeOptions retime;
  bool event_tip_markers = true;     // re-time with the fingertip markers' heights when present
  int tablet_iterations = 4;
  // Final clock (and in-plane tablet map) from the paths of moving contacts (trajectory.hpp)
  // after the event fit, which stays the fallback.
  bool refine_trajectories = true;
  TrajectoryFitOptions trajectory;
  int trajectory_rounds = 2;          // labels <-> fit
  // Samples this close to their contact's first or last frame are left out: while the pad
  // lands or rolls off, the touch centroid does not follow the fingertip.
  double trajectory_edge_s = 0.05;
  // The trajectory and event clocks are independent measurements: when they differ (mid-log)
  // by more than this many combined standard errors, the event clock stands.
  double trajectory_agreement_se = 4.0;
  bool trajectory_tip_markers = true; // fingertips carried from the tip markers where the recording has them
  std::filesystem::path marker_map;  // for pose_source = markers; empty: the model's sites
  MarkerFitOptions marker_fit;
  std::uint64_t seed = 1;
};

struct LabelStats {
  int samples = 0;              // touch samples (contact x frame) written
  int contacts = 0;             // distinct contact ids
  double agreement = 0.0;       // final label == that frame's nearest-fingertip assignment
  double stable_contacts = 0.0; // contacts whose per-frame assignment never changes
  double mean_distance_mm = 0.0;  // touch point to its labelled fingertip
  double in_contact_fraction = 0.0;  // labelled fingertip below the contact height
  int conflicts = 0;            // frames where two contacts voted for one finger
  int extra_contacts = 0;       // contacts beyond five in a frame (dropped)
};

struct SyncResult {
  // One row per written frame.
  std::vector<double> time_s, touch_time_s;
  Eigen::MatrixXd touch_in;  // N x 10
  Eigen::Matrix<std::int8_t, Eigen::Dynamic, Eigen::Dynamic> contact;  // N x 5
  Eigen::MatrixXi contact_id;  // N x 5
  Eigen::MatrixXd pose;        // N x dofs, root in T
  Eigen::MatrixXd wrist_cm;    // N x 3
  std::vector<int> trial;
  std::vector<std::string> dof_names, dof_units;

  ClockFit clock;
  EventClockFit events;                // the event refinement (events.ok: applied)
  TrajectoryFit trajectory;            // the trajectory refinement (trajectory.ok: applied)
  std::string clock_source;            // "trajectory", "events" or "counts": what the final clock is
  // The final clock at a touch time inside the data, where it is best determined (clock.offset_s
  // is at t_touch = 0): the trajectory fit's reference (TrajectoryFit), else the mean time of
  // the matched events with the event fit's offset SE; 0 / 0 for the count clock (SE unknown).
  double reference_touch_time_s = 0.0, reference_offset_s = 0.0, reference_offset_se_s = 0.0;
  int trajectory_marker_fingers = 0;   // fingers whose path came from their tip marker
  TrialSegmentation trials;
  int frames_outside_trials = 0;       // touch frames outside the descriptor's [[trials]] (not written)
  double event_threshold_mm = 0.0;
  int event_marker_fingers = 0;        // fingers re-timed with their tip marker
  double coarse_offset_s = 0.0;        // with contact_height_mm
  double contact_threshold_mm = 0.0;   // the offset search's threshold
  TabletPose tablet;
  std::string tablet_source;           // "descriptor", "corner_markers", "estimated"
  PlaneFit plane;
  double similarity_scale = 1.0;       // of the 2-D similarity fit (1 = device size agrees)
  double tablet_fit_rms_mm = 0.0;
  LabelStats labels;
  int frames_outside = 0;        // touch frames outside the mocap recording
  int frames_dropped_invalid = 0;  // neighbouring mocap frames without a pose
  int mocap_frames = 0, mocap_valid_frames = 0, touch_frames = 0;
  std::string pose_source;       // "model_outputs" | "markers"
  Eigen::VectorXd marker_rms_mm;  // per mocap frame when fitted to markers
  double marker_scale = 1.0;
  std::vector<std::filesystem::path> inputs;
};

// Throws InputError / IoError / ConfigError with the file and record for bad input.
SyncResult SynchronizeSession(const SessionDescriptor& descriptor, const SyncOptions& options);

// Throws InputError naming the violated invariant of docs/data-format.md.
void ValidateSession(const SyncResult& result);

// Validates, then writes atomically.
void WriteSyncedSession(const std::filesystem::path& path, const SessionDescriptor& descriptor,
                        const SyncResult& result, const Provenance& provenance);

}  // namespace handpose::sync
