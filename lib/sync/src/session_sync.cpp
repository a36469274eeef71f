#include "handpose/sync/session_sync.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <numeric>

#include <Eigen/Geometry>
#include <fmt/format.h>

#include "handpose/core/error.hpp"
#include "handpose/core/logging.hpp"
#include "handpose/core/units.hpp"
#include "handpose/io/h5_file.hpp"
#include "handpose/io/formats.hpp"
#include "handpose/mocap/mocap.hpp"
#include "handpose/touch/touch_log.hpp"
#include "handpose/touch/tuio.hpp"
#include "handpose/kinematics/forward_kinematics.hpp"

namespace handpose::sync {
namespace {

using kinematics::kNumFingers;
namespace fs = std::filesystem;

std::string Lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

io::TouchLog ReadTouch(const SessionDescriptor& d) {
  const std::string ext = Lower(d.touch_file.extension().string());
  io::TouchLog log;
  if (ext == ".osc" || ext == ".tuio" || ext == ".slip") {
    log = io::ReadTuioLog(d.touch_file, d.device);
  } else if (ext == ".csv") {
    io::TouchCsvReadOptions o;
    o.units = d.touch_units;
    log = io::ReadTouchCsv(d.touch_file, d.device, o);
  } else {
    throw InputError::At(d.descriptor_path.string(), "touch.file",
                         "a .osc (TUIO 1.1 SLIP log) or .csv (handpose touch CSV) file", d.touch_file.string());
  }
  if (log.frames.empty() && !log.events.empty()) log.frames = io::FramesFromEvents(log.events);
  const std::string f = d.touch_file.string();
  if (log.frames.empty()) throw InputError::At(f, "", "touch frames", "an empty touch log");
  bool any = false;
  for (std::size_t k = 0; k < log.frames.size(); ++k) {
    const auto& fr = log.frames[k];
    if (!std::isfinite(fr.time_s)) throw InputError::At(f, fmt::format("frame {}", k), "a finite time", "NaN/inf");
    if (k > 0 && !(fr.time_s > log.frames[k - 1].time_s))
      throw InputError::At(f, fmt::format("frame {}", k), "increasing timestamps",
                           fmt::format("{:.6f} s after {:.6f} s (timestamps going backwards)", fr.time_s,
                                       log.frames[k - 1].time_s));
    for (const auto& c : fr.contacts)
      if (!std::isfinite(c.x_in) || !std::isfinite(c.y_in))
        throw InputError::At(f, fmt::format("frame {} contact {}", k, c.contact_id), "finite positions", "NaN/inf");
    any = any || !fr.contacts.empty();
  }
  if (!any) throw InputError::At(f, "", "at least one touch contact", "no contact in any frame");
  return log;
}

// Joint-angle model outputs -> poses in the mocap frame (rows per frame, NaN when missing).
bool PosesFromModelOutputs(const kinematics::HandModel& model, const io::MocapRecording& rec, const std::string& file,
                           bool required, Eigen::MatrixXd* q) {
  const io::MocapChannel* pos = rec.FindOutput("root_position");
  const io::MocapChannel* ang = rec.FindOutput("root_angles");
  if (pos == nullptr || ang == nullptr) {
    if (required)
      throw InputError::At(file, "model outputs", "root_position and root_angles joint-angle channels",
                           "none (use pose_source = \"markers\")");
    return false;
  }
  const int n = rec.num_frames();
  q->setConstant(n, model.num_dofs(), std::numeric_limits<double>::quiet_NaN());
  auto check_units = [&](const io::MocapChannel& ch, int comps, std::initializer_list<const char*> ok) {
    if (ch.values.cols() < comps || ch.values.rows() != n)
      throw InputError::At(file, "model output " + ch.name, fmt::format("{} components x {} frames", comps, n),
                           fmt::format("{} x {}", ch.values.cols(), ch.values.rows()));
    for (int c = 0; c < comps; ++c) {
      const std::string u = c < static_cast<int>(ch.units.size()) ? ch.units[static_cast<std::size_t>(c)] : "";
      if (std::find_if(ok.begin(), ok.end(), [&](const char* s) { return u == s; }) == ok.end())
        throw InputError::At(file, "model output " + ch.name, fmt::format("units {}", *ok.begin()), "'" + u + "'");
    }
  };
  auto angle_scale = [](const io::MocapChannel& ch) { return !ch.units.empty() && ch.units[0] == "rad" ? 1.0 : kRadPerDeg; };
  const kinematics::Joint& root = model.joints()[0];
  if (root.num_dofs != 6) throw InputError::At(file, "hand model", "a free root joint", model.joints()[0].name);
  check_units(*pos, 3, {"mm"});
  check_units(*ang, 3, {"deg", "rad"});
  q->leftCols(3) = pos->values.leftCols(3) / kMmPerCm;
  q->middleCols(3, 3) = ang->values.leftCols(3) * angle_scale(*ang);
  std::vector<std::string> missing;
  for (const kinematics::Joint& j : model.joints()) {
    if (j.parent < 0 || j.num_dofs == 0) continue;
    const io::MocapChannel* ch = rec.FindOutput(j.name + "_angles");
    if (ch == nullptr) {
      missing.push_back(j.name + "_angles");
      continue;
    }
    check_units(*ch, j.num_dofs, {"deg", "rad"});
    q->middleCols(j.first_dof, j.num_dofs) = ch->values.leftCols(j.num_dofs) * angle_scale(*ch);
  }
  if (!missing.empty()) {
    std::string list;
    for (const auto& m : missing) list += (list.empty() ? "" : ", ") + m;
    throw InputError::At(file, "model outputs", "a joint-angle channel for every joint of " + model.name(),
                         "missing " + list);
  }
  return true;
}

Eigen::VectorXd RootToTablet(const TabletPose& t, const Eigen::VectorXd& q_m) {
  Eigen::VectorXd q = q_m;
  const Eigen::Matrix3d rt = t.mocap_from_tablet_r.transpose();
  q.head<3>() = rt * (q_m.head<3>() - t.mocap_from_tablet_t_cm);
  q.segment<3>(3) = ZyxFromRotation(rt * RotationZyx(q_m[3], q_m[4], q_m[5]));
  return q;
}

struct Kin {
  Eigen::MatrixXd q;  // frames x dofs, mocap frame
  std::vector<bool> valid;
  std::vector<Eigen::Matrix<double, kNumFingers, 3>> tips;  // cm, mocap frame
  // The fingertip paths of the trajectory fit (cm, mocap frame, NaN = unknown): the tip
  // marker carried rigidly to the fingertip site with the distal segment's orientation
  // where the finger has a tip marker (its error is the cameras', white), else `tips`.
  std::vector<Eigen::Matrix<double, kNumFingers, 3>> paths;
  std::vector<std::array<Eigen::Matrix3d, kNumFingers>> segment_r;  // mocap_from_distal-segment rotations
};

// Interpolates fingertips (mocap frame) at mocap time t; false when outside/invalid.
bool TipsAt(const Kin& k, double rate, double t, Eigen::Matrix<double, kNumFingers, 3>* out) {
  const double x = t * rate;
  const int n = static_cast<int>(k.valid.size());
  if (x < 0 || x > n - 1) return false;
  const int i0 = std::min(static_cast<int>(std::floor(x)), n - 1), i1 = std::min(i0 + 1, n - 1);
  if (!k.valid[static_cast<std::size_t>(i0)] || !k.valid[static_cast<std::size_t>(i1)]) return false;
  const double w = x - i0;
  *out = (1 - w) * k.tips[static_cast<std::size_t>(i0)] + w * k.tips[static_cast<std::size_t>(i1)];
  return true;
}

}  // namespace

SyncResult SynchronizeSession(const SessionDescriptor& d, const SyncOptions& o) {
  SyncResult r;
  const std::string mocap_file = d.mocap_file.string(), touch_file = d.touch_file.string();
  const kinematics::HandModel model = kinematics::HandModel::FromToml(d.hand_model_path);
  io::MocapRecording rec = io::ReadMocap(d.mocap_file);
  rec.CheckInvariants(mocap_file);
  if (!d.marker_prefix.empty()) {
    for (auto& l : rec.marker_labels)
      if (l.rfind(d.marker_prefix, 0) == 0) l = l.substr(d.marker_prefix.size());
  }
  if (!(rec.rate_hz > 0) || rec.num_frames() < 2)
    throw InputError::At(mocap_file, "", "a recording with a frame rate and at least 2 frames",
                         fmt::format("{} frames at {} Hz", rec.num_frames(), rec.rate_hz));
  const io::TouchLog touch = ReadTouch(d);
  r.inputs = {d.descriptor_path, d.mocap_file, d.touch_file, d.hand_model_path};
  const int n = rec.num_frames();
  r.mocap_frames = n;
  r.touch_frames = static_cast<int>(touch.frames.size());

  // ---- poses in the mocap frame ----
  Kin kin;
  const bool want_markers = d.pose_source == PoseSource::kMarkers;
  if (want_markers || !PosesFromModelOutputs(model, rec, mocap_file, d.pose_source == PoseSource::kModelOutputs, &kin.q)) {
    const MarkerMap map = o.marker_map.empty() ? MarkerMapFromModel(model, rec.marker_labels, d.marker_map)
                                               : ReadMarkerMap(o.marker_map, model);
    if (!o.marker_map.empty()) r.inputs.push_back(o.marker_map);
    bool has_tips = false;
    for (const auto& e : map.entries) {
      for (const auto& tip : model.fingertips()) has_tips = has_tips || e.joint == tip.joint;
    }
    if (!has_tips)
      throw InputError::At(mocap_file, "markers", "fingertip (distal segment) markers or joint-angle model outputs",
                           fmt::format("{} mapped markers, none on a distal segment", map.entries.size()));
    const MarkerFitResult fit = FitMarkers(model, rec, map, o.marker_fit);
    kin.q.setConstant(n, model.num_dofs(), std::numeric_limits<double>::quiet_NaN());
    for (int i = 0; i < n; ++i)
      if (fit.poses[static_cast<std::size_t>(i)].size() == model.num_dofs()) kin.q.row(i) = fit.poses[static_cast<std::size_t>(i)].transpose();
    r.pose_source = "markers";
    r.marker_rms_mm = fit.rms_mm;
    r.marker_scale = fit.scale;
  } else {
    r.pose_source = "model_outputs";
  }
  kin.valid.assign(static_cast<std::size_t>(n), false);
  kin.tips.resize(static_cast<std::size_t>(n));
  kin.paths.assign(static_cast<std::size_t>(n),
                   Eigen::Matrix<double, kNumFingers, 3>::Constant(std::numeric_limits<double>::quiet_NaN()));
  if (o.refine_trajectories) kin.segment_r.resize(static_cast<std::size_t>(n));
  // Tip markers: recording index and skeleton offset of each finger's distal-segment marker.
  std::array<int, kNumFingers> tip_marker{};
  std::array<Eigen::Vector3d, kNumFingers> tip_lever{};  // fingertip site minus marker site (distal frame, cm)
  tip_marker.fill(-1);
  if (o.refine_trajectories && o.trajectory_tip_markers && !rec.marker_labels.empty()) {
    const MarkerMap map = o.marker_map.empty() ? MarkerMapFromModel(model, rec.marker_labels, d.marker_map)
                                               : ReadMarkerMap(o.marker_map, model);
    for (int f = 0; f < kNumFingers; ++f) {
      const kinematics::Site& tip = model.fingertips()[static_cast<std::size_t>(f)];
      const auto it = std::find_if(map.entries.begin(), map.entries.end(),
                                   [&](const MarkerMapEntry& e) { return e.joint == tip.joint; });
      if (it == map.entries.end()) continue;
      const auto idx = rec.MarkerIndex(it->label);
      if (!idx) continue;
      tip_marker[static_cast<std::size_t>(f)] = static_cast<int>(*idx);
      tip_lever[static_cast<std::size_t>(f)] = tip.offset_cm - it->offset_cm;
      ++r.trajectory_marker_fingers;
    }
  }
  kinematics::HandModelData data(model);
  std::vector<Eigen::Vector3d> all_tips;
  for (int i = 0; i < n; ++i) {
    if (!kin.q.row(i).allFinite()) continue;
    kinematics::ForwardKinematics(model, kin.q.row(i).transpose(), &data);
    kin.valid[static_cast<std::size_t>(i)] = true;
    // A marker fit's bone scale stretches the hand about the wrist.
    const Eigen::RowVector3d wrist = kin.q.row(i).head<3>();
    kin.tips[static_cast<std::size_t>(i)] = (r.marker_scale * (data.fingertip_world.rowwise() - wrist)).rowwise() + wrist;
    for (int f = 0; f < kNumFingers; ++f) {
      if (o.refine_trajectories)
        kin.segment_r[static_cast<std::size_t>(i)][static_cast<std::size_t>(f)] =
            data.joint_world[static_cast<std::size_t>(model.fingertips()[static_cast<std::size_t>(f)].joint)].linear();
      const int m = tip_marker[static_cast<std::size_t>(f)];
      if (m < 0) {
        kin.paths[static_cast<std::size_t>(i)].row(f) = kin.tips[static_cast<std::size_t>(i)].row(f);
      } else if (rec.visible(i, m)) {
        const Eigen::Matrix3d rot = data.joint_world[static_cast<std::size_t>(model.fingertips()[static_cast<std::size_t>(f)].joint)].linear();
        kin.paths[static_cast<std::size_t>(i)].row(f) =
            (rec.positions_mm[static_cast<std::size_t>(i)].col(m) / kMmPerCm + r.marker_scale * rot * tip_lever[static_cast<std::size_t>(f)]).transpose();
      }
    }
    for (int f = 0; f < kNumFingers; ++f) all_tips.emplace_back(kin.tips[static_cast<std::size_t>(i)].row(f).transpose());
    ++r.mocap_valid_frames;
  }
  if (r.mocap_valid_frames < 2)
    throw InputError::At(mocap_file, "poses", "at least 2 frames with a complete pose",
                         fmt::format("{} of {}", r.mocap_valid_frames, n));

  // ---- tablet plane ----
  bool estimate_inplane = false;
  if (d.tablet && d.tablet->rotation_zyx_deg) {
    const auto& a = *d.tablet->rotation_zyx_deg;
    const auto& t = *d.tablet->translation_mm;
    r.tablet.mocap_from_tablet_r = RotationZyx(a[0] * kRadPerDeg, a[1] * kRadPerDeg, a[2] * kRadPerDeg);
    r.tablet.mocap_from_tablet_t_cm = Eigen::Vector3d(t[0], t[1], t[2]) / kMmPerCm;
    r.tablet_source = "descriptor";
  } else if (d.tablet) {
    std::array<Eigen::Vector3d, 3> c;
    for (int k = 0; k < 3; ++k) {
      const std::string& label = d.tablet->corner_markers[static_cast<std::size_t>(k)];
      const auto idx = rec.MarkerIndex(label);
      if (!idx) throw InputError::At(mocap_file, "tablet.corner_markers", "marker " + label, "no such label");
      Eigen::Vector3d sum = Eigen::Vector3d::Zero();
      int cnt = 0;
      for (int i = 0; i < n; ++i)
        if (rec.visible(i, *idx)) sum += rec.positions_mm[static_cast<std::size_t>(i)].col(*idx), ++cnt;
      if (cnt == 0) throw InputError::At(mocap_file, "marker " + label, "visible samples", "none");
      c[static_cast<std::size_t>(k)] = sum / cnt / kMmPerCm;
    }
    r.tablet = TabletFromCorners(c[0], c[1], c[2]);
    r.tablet_source = "corner_markers";
  } else {
    r.plane = FitContactPlane(all_tips, o.plane_inlier_mm, o.seed, mocap_file);
    r.tablet = TabletFromPlane(r.plane, Eigen::Matrix2d::Identity(), Eigen::Vector2d::Zero());
    LogDebug("{}: tablet plane through ({:.2f}, {:.2f}, {:.2f}) cm, normal into the tablet ({:.4f}, {:.4f}, {:.4f}), "
             "{} of {} fingertip positions within {} mm (RMS {:.2f} mm)",
             d.name, r.plane.point_cm.x(), r.plane.point_cm.y(), r.plane.point_cm.z(), r.plane.into.x(),
             r.plane.into.y(), r.plane.into.z(), r.plane.inliers, all_tips.size(), o.plane_inlier_mm, r.plane.rms_mm);
    r.tablet_source = "estimated";
    estimate_inplane = true;
  }

  // ---- contact signals ----
  std::vector<double> mt(static_cast<std::size_t>(n));
  std::vector<Eigen::Matrix<double, kNumFingers, 1>> height(static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i) {
    mt[static_cast<std::size_t>(i)] = i / rec.rate_hz;
    if (!kin.valid[static_cast<std::size_t>(i)]) continue;
    for (int f = 0; f < kNumFingers; ++f)
      height[static_cast<std::size_t>(i)][f] = r.tablet.Height(kin.tips[static_cast<std::size_t>(i)].row(f).transpose());
  }
  auto mocap_counts = [&](double thr_cm) {
    std::vector<int> c(static_cast<std::size_t>(n), -1);
    for (int i = 0; i < n; ++i) {
      if (!kin.valid[static_cast<std::size_t>(i)]) continue;
      c[static_cast<std::size_t>(i)] = static_cast<int>((height[static_cast<std::size_t>(i)].array() < thr_cm).count());
    }
    return c;
  };
  std::vector<double> tt;
  std::vector<int> tc;
  for (const auto& fr : touch.frames) {
    tt.push_back(fr.time_s);
    tc.push_back(static_cast<int>(fr.contacts.size()));
  }
  OffsetOptions oo;
  oo.max_offset_s = d.sync.max_offset_s;
  oo.min_overlap_s = d.sync.min_overlap_s;
  oo.basin_halfwidth_s = o.basin_halfwidth_s;
  oo.min_margin = o.min_margin;
  const double thr_cm = d.sync.contact_height_mm / kMmPerCm;
  const std::string context = fmt::format("{} + {}", mocap_file, touch_file);
  // With the event refinement the drift comes from the events; the count windows'
  // drift is only the fallback when too few events match.
  const bool count_drift = d.sync.fit_drift && !o.refine_events;
  r.clock = FitClock(mt, mocap_counts(thr_cm), tt, tc, oo, count_drift, o.drift, context);
  r.coarse_offset_s = r.clock.offset_s;
  r.contact_threshold_mm = d.sync.contact_height_mm;
  if (o.match_contact_time) {
    // The level at which the mocap's finger-contact time over the overlap equals the
    // touch log's: a fixed threshold above the contact height makes every mocap
    // contact longer than its touch, leaving a flat-bottomed mismatch curve.
    const double scale = 1.0 + r.clock.drift_ppm * 1e-6;
    double touch_time = 0;
    std::vector<double> hs;
    double t_lo = 1e300, t_hi = -1e300;
    for (std::size_t k = 0; k + 1 < tt.size(); ++k) {
      const double a = r.clock.offset_s + scale * tt[k], b = r.clock.offset_s + scale * tt[k + 1];
      if (a < 0 || b > mt.back()) continue;
      touch_time += (b - a) * tc[k];
      t_lo = std::min(t_lo, a), t_hi = std::max(t_hi, b);
    }
    for (int i = 0; i < n; ++i) {
      if (!kin.valid[static_cast<std::size_t>(i)] || mt[static_cast<std::size_t>(i)] < t_lo || mt[static_cast<std::size_t>(i)] > t_hi) continue;
      for (int f = 0; f < kNumFingers; ++f) hs.push_back(height[static_cast<std::size_t>(i)][f]);
    }
    const auto want = static_cast<std::size_t>(std::llround(touch_time * rec.rate_hz));
    if (!hs.empty() && want > 0 && want < hs.size()) {
      std::nth_element(hs.begin(), hs.begin() + static_cast<std::ptrdiff_t>(want), hs.end());
      const double level = std::min(thr_cm, hs[want]);
      if (level > 0.0) {
        OffsetOptions fine = oo;
        fine.center_s = r.clock.global.offset_s;
        fine.max_offset_s = std::min(oo.max_offset_s, 2.0);
        ClockFit refit = FitClock(mt, mocap_counts(level), tt, tc, fine, count_drift, o.drift, context);
        refit.global.margin = r.clock.global.margin;  // ambiguity is judged on the full window
        refit.global.second_offset_s = r.clock.global.second_offset_s;
        refit.global.curve = r.clock.global.curve;
        r.clock = refit;
        r.contact_threshold_mm = level * kMmPerCm;
      }
    }
  }
  if (o.refine_events) {
    // Individual touch-downs and lift-offs against the fingertip threshold crossings.
    r.event_threshold_mm = o.event_threshold_mm > 0 ? o.event_threshold_mm : r.contact_threshold_mm;
    Eigen::MatrixXd h(n, kNumFingers);
    for (int i = 0; i < n; ++i)
      for (int f = 0; f < kNumFingers; ++f)
        h(i, f) = kin.valid[static_cast<std::size_t>(i)] ? height[static_cast<std::size_t>(i)][f]
                                                         : std::numeric_limits<double>::quiet_NaN();
    std::vector<std::vector<int>> ids;
    ids.reserve(touch.frames.size());
    for (const auto& fr : touch.frames) {
      std::vector<int> v;
      for (const auto& c : fr.contacts) v.push_back(c.contact_id);
      ids.push_back(std::move(v));
    }
    EventFitOptions eo = o.events;
    eo.fit_drift = eo.fit_drift && d.sync.fit_drift;
    const std::vector<ContactEvent> mocap_events = MocapContactEvents(
        mt, h, r.event_threshold_mm / kMmPerCm, o.event_hysteresis_mm / kMmPerCm, o.event_min_contact_s);
    const std::vector<ContactEvent> touch_events = TouchContactEvents(tt, ids);
    r.events = FitClockToEvents(mocap_events, touch_events, r.clock.offset_s, eo.fit_drift ? 0.0 : r.clock.drift_ppm, eo,
                                context);
    if (r.events.ok && o.event_local_level) {
      // Timing heights: a finger's tip marker where the recording has one (its noise is
      // the camera system's, independent from frame to frame), else the posed fingertip.
      Eigen::MatrixXd timing = h;
      if (o.event_tip_markers && !rec.marker_labels.empty()) {
        const MarkerMap map = MarkerMapFromModel(model, rec.marker_labels, d.marker_map);
        for (int f = 0; f < kNumFingers; ++f) {
          const auto it = std::find_if(map.entries.begin(), map.entries.end(), [&](const MarkerMapEntry& e) {
            return e.joint == model.fingertips()[static_cast<std::size_t>(f)].joint;
          });
          if (it == map.entries.end()) continue;
          const auto idx = rec.MarkerIndex(it->label);
          if (!idx) continue;
          for (int i = 0; i < n; ++i)
            timing(i, f) = rec.visible(i, *idx)
                               ? r.tablet.Height(rec.positions_mm[static_cast<std::size_t>(i)].col(*idx) / kMmPerCm)
                               : std::numeric_limits<double>::quiet_NaN();
          ++r.event_marker_fingers;
        }
      }
      // The first fit's intercepts say where threshold crossings lie relative to the
      // (symmetric) transition; re-time against the resting height there and refit.
      const double shift_b = r.events.begin_intercept_s - r.events.offset_s;
      const double shift_e = r.events.end_intercept_s - r.events.offset_s;
      const EventClockFit refit =
          FitClockToEvents(RetimeMocapEvents(mt, timing, mocap_events, shift_b, shift_e, o.retime), touch_events,
                           r.events.offset_s, eo.fit_drift ? r.events.drift_ppm : r.clock.drift_ppm, eo, context);
      if (refit.ok) r.events = refit;
    }
    if (r.events.ok && !touch_events.empty()) {
      // The count clock is right to a few ms: an event clock that disagrees by more than
      // the matching window in the middle of the log matched the wrong transitions.
      const double mid = (touch_events.front().time_s + touch_events.back().time_s) / 2;
      const double gap = r.events.offset_s + r.events.drift_ppm * 1e-6 * mid -
                         (r.clock.offset_s + r.clock.drift_ppm * 1e-6 * mid);
      if (std::abs(gap) > o.events.first_window_s) {
        LogWarn("{}: the event clock differs from the contact-count clock by {:+.1f} ms; kept the count clock",
                context, gap * 1e3);
        r.events.ok = false;
      }
    }
    if (!r.events.ok && d.sync.fit_drift) {
      OffsetOptions fine = oo;
      fine.center_s = r.clock.global.offset_s;
      fine.max_offset_s = std::min(oo.max_offset_s, 2.0);
      ClockFit refit = FitClock(mt, mocap_counts(r.contact_threshold_mm / kMmPerCm), tt, tc, fine, true, o.drift, context);
      refit.global.margin = r.clock.global.margin;
      refit.global.second_offset_s = r.clock.global.second_offset_s;
      refit.global.curve = r.clock.global.curve;
      r.clock = refit;
    }
    if (r.events.ok) {
      r.clock.offset_s = r.events.offset_s;
      r.clock.drift_ppm = r.events.drift_ppm;
      if (eo.fit_drift) {
        r.clock.line_drift_ppm = r.events.line_drift_ppm;
        r.clock.drift_se_ppm = r.events.drift_se_ppm;
      }
    }
  }
  const double scale = 1.0 + r.clock.drift_ppm * 1e-6;
  auto mocap_time = [&](double t_touch) { return r.clock.offset_s + scale * t_touch; };
  LogInfo("{}: clock offset {:+.4f} s, drift {:+.2f} ppm, mismatch {:.4f}, margin {:.4f}", d.name, r.clock.offset_s,
          r.clock.drift_ppm, r.clock.mismatch_min, r.clock.global.margin);

  // ---- in-plane tablet pose: touches (T, cm) -> in-contact fingertips (plane coordinates) ----
  if (estimate_inplane) {
    const auto [e1, e2] = PlaneBasis(r.plane.into);
    auto uv = [&](const Eigen::Vector3d& p) {
      return Eigen::Vector2d(e1.dot(p - r.plane.point_cm), e2.dot(p - r.plane.point_cm));
    };
    std::vector<Eigen::Vector2d> src, dst;
    for (const auto& fr : touch.frames) {
      if (fr.contacts.empty()) continue;
      Eigen::Matrix<double, kNumFingers, 3> tips;
      if (!TipsAt(kin, rec.rate_hz, mocap_time(fr.time_s), &tips)) continue;
      Eigen::Vector2d cs = Eigen::Vector2d::Zero(), cd = Eigen::Vector2d::Zero();
      int in = 0;
      for (int f = 0; f < kNumFingers; ++f) {
        if (r.plane.Height(tips.row(f).transpose()) >= thr_cm) continue;
        cd += uv(tips.row(f).transpose());
        ++in;
      }
      if (in != static_cast<int>(fr.contacts.size())) continue;
      for (const auto& c : fr.contacts) cs += Eigen::Vector2d(c.x_in, c.y_in) * kCmPerInch;
      src.push_back(cs / in);
      dst.push_back(cd / in);
    }
    if (src.size() < 10)
      throw InputError::At(context, "tablet fit", "at least 10 touch frames whose contact count equals the mocap's",
                           fmt::format("{}", src.size()));
    auto fit = [&](bool with_scaling) {
      Eigen::MatrixXd a(2, static_cast<Eigen::Index>(src.size())), b(2, static_cast<Eigen::Index>(src.size()));
      for (std::size_t i = 0; i < src.size(); ++i) a.col(static_cast<Eigen::Index>(i)) = src[i], b.col(static_cast<Eigen::Index>(i)) = dst[i];
      return Eigen::Matrix3d(Eigen::umeyama(a, b, with_scaling));
    };
    Eigen::Matrix3d m = fit(false);
    for (int it = 0; it < o.tablet_iterations; ++it) {
      // Touch-to-fingertip pairs by assignment under the current map.
      std::vector<Eigen::Vector2d> s2, d2;
      for (const auto& fr : touch.frames) {
        if (fr.contacts.empty() || fr.contacts.size() > 5) continue;
        Eigen::Matrix<double, kNumFingers, 3> tips;
        if (!TipsAt(kin, rec.rate_hz, mocap_time(fr.time_s), &tips)) continue;
        std::vector<Eigen::Vector2d> cand;
        for (int f = 0; f < kNumFingers; ++f)
          if (r.plane.Height(tips.row(f).transpose()) < thr_cm) cand.push_back(uv(tips.row(f).transpose()));
        if (cand.size() < fr.contacts.size()) continue;
        Eigen::MatrixXd cost(static_cast<Eigen::Index>(fr.contacts.size()), static_cast<Eigen::Index>(cand.size()));
        std::vector<Eigen::Vector2d> mapped;
        for (std::size_t j = 0; j < fr.contacts.size(); ++j) {
          const Eigen::Vector2d p = Eigen::Vector2d(fr.contacts[j].x_in, fr.contacts[j].y_in) * kCmPerInch;
          mapped.push_back(m.topLeftCorner<2, 2>() * p + m.topRightCorner<2, 1>());
          for (std::size_t c = 0; c < cand.size(); ++c) cost(static_cast<Eigen::Index>(j), static_cast<Eigen::Index>(c)) = (mapped[j] - cand[c]).norm();
        }
        const std::vector<int> a = AssignMinCost(cost);
        for (std::size_t j = 0; j < a.size(); ++j) {
          if (cost(static_cast<Eigen::Index>(j), a[j]) > 3.0) continue;  // cm: not this contact's finger
          s2.push_back(Eigen::Vector2d(fr.contacts[j].x_in, fr.contacts[j].y_in) * kCmPerInch);
          d2.push_back(cand[static_cast<std::size_t>(a[j])]);
        }
      }
      if (s2.size() < 10) break;
      src = s2;
      dst = d2;
      m = fit(false);
    }
    const Eigen::Matrix3d ms = fit(true);
    r.similarity_scale = ms.topLeftCorner<2, 2>().determinant() > 0 ? std::sqrt(ms.topLeftCorner<2, 2>().determinant()) : 0.0;
    double ss = 0;
    for (std::size_t i = 0; i < src.size(); ++i)
      ss += (m.topLeftCorner<2, 2>() * src[i] + m.topRightCorner<2, 1>() - dst[i]).squaredNorm();
    r.tablet_fit_rms_mm = kMmPerCm * std::sqrt(ss / static_cast<double>(src.size()));
    r.tablet = TabletFromPlane(r.plane, m.topLeftCorner<2, 2>(), m.topRightCorner<2, 1>());
  }

  // ---- trajectory refinement: touch paths against fingertip paths (docs/sync.md §5) ----
  r.clock_source = r.events.ok ? "events" : "counts";
  if (o.refine_trajectories) {
    // Labels for the fit: per frame the minimum-distance assignment of the contacts to
    // the five (posed) fingertips in T, then each contact's majority finger.
    std::map<int, std::pair<double, double>> life;  // contact id -> first, last frame time (touch clock)
    for (const auto& fr : touch.frames)
      for (const auto& c : fr.contacts) {
        auto [it, inserted] = life.try_emplace(c.contact_id, fr.time_s, fr.time_s);
        if (!inserted) it->second.second = fr.time_s;
      }
    auto label_samples = [&]() {
      std::vector<TrajectorySample> out;
      std::vector<char> keep;
      std::vector<int> ids;
      std::map<int, std::array<int, kNumFingers>> votes;
      std::vector<int> frame_label;
      for (const auto& fr : touch.frames) {
        if (fr.contacts.empty() || fr.contacts.size() > static_cast<std::size_t>(kNumFingers)) continue;
        Eigen::Matrix<double, kNumFingers, 3> tips;
        if (!TipsAt(kin, rec.rate_hz, mocap_time(fr.time_s), &tips)) continue;
        Eigen::MatrixXd cost(static_cast<Eigen::Index>(fr.contacts.size()), kNumFingers);
        for (std::size_t j = 0; j < fr.contacts.size(); ++j) {
          const Eigen::Vector3d p(fr.contacts[j].x_in * kCmPerInch, fr.contacts[j].y_in * kCmPerInch, 0.0);
          for (int f = 0; f < kNumFingers; ++f)
            cost(static_cast<Eigen::Index>(j), f) = (r.tablet.ToTablet(tips.row(f).transpose()) - p).norm();
        }
        const std::vector<int> a = AssignMinCost(cost);
        for (std::size_t j = 0; j < fr.contacts.size(); ++j) {
          TrajectorySample smp;
          smp.touch_time_s = fr.time_s;
          smp.xy_cm = Eigen::Vector2d(fr.contacts[j].x_in, fr.contacts[j].y_in) * kCmPerInch;
          out.push_back(smp);
          const auto& span = life[fr.contacts[j].contact_id];
          keep.push_back(fr.time_s - span.first >= o.trajectory_edge_s && span.second - fr.time_s >= o.trajectory_edge_s);
          ids.push_back(fr.contacts[j].contact_id);
          frame_label.push_back(a[j]);
          ++votes.try_emplace(fr.contacts[j].contact_id, std::array<int, kNumFingers>{}).first->second[static_cast<std::size_t>(a[j])];
        }
      }
      std::vector<TrajectorySample> kept;
      for (std::size_t k = 0; k < out.size(); ++k) {
        if (!keep[k]) continue;
        const auto& v = votes[ids[k]];
        out[k].finger = static_cast<int>(std::max_element(v.begin(), v.end()) - v.begin());
        kept.push_back(out[k]);
      }
      return kept;
    };
    std::vector<int> previous_labels;
    for (int round = 0; round < o.trajectory_rounds; ++round) {
      std::vector<TrajectorySample> samples = label_samples();
      std::vector<int> labels;
      for (const auto& smp : samples) labels.push_back(smp.finger);
      // Same labels as the last fit: refitting would return the same clock.
      if (round > 0 && labels == previous_labels) break;
      previous_labels = labels;
      // Paths in the plane coordinates of the current T (x, y); the fit's 2-D map is
      // then a correction of the current in-plane pose.
      FingertipPaths paths;
      paths.rate_hz = rec.rate_hz;
      paths.uv_cm.setConstant(n, 2 * kNumFingers, std::numeric_limits<double>::quiet_NaN());
      paths.segment_rows.setConstant(n, 6 * kNumFingers, std::numeric_limits<double>::quiet_NaN());
      const Eigen::Matrix3d tablet_from_mocap = r.tablet.mocap_from_tablet_r.transpose();
      for (int i = 0; i < n; ++i) {
        if (!kin.valid[static_cast<std::size_t>(i)]) continue;
        for (int f = 0; f < kNumFingers; ++f) {
          const Eigen::Vector3d p = kin.paths[static_cast<std::size_t>(i)].row(f).transpose();
          if (p.allFinite()) paths.uv_cm.row(i).segment<2>(2 * f) = r.tablet.ToTablet(p).head<2>().transpose();
          const Eigen::Matrix3d ts = tablet_from_mocap * kin.segment_r[static_cast<std::size_t>(i)][static_cast<std::size_t>(f)];
          paths.segment_rows.row(i).segment<3>(6 * f) = ts.row(0);
          paths.segment_rows.row(i).segment<3>(6 * f + 3) = ts.row(1);
        }
      }
      TrajectoryFitOptions to = o.trajectory;
      to.fit_drift = to.fit_drift && d.sync.fit_drift;
      to.drift_prior_ppm = o.events.drift_prior_ppm;
      TrajectoryFit tf = FitClockToTrajectories(paths, samples, r.clock.offset_s, r.clock.drift_ppm, 0.0,
                                                Eigen::Vector2d::Zero(), to);
      if (tf.ok && r.events.ok && !samples.empty()) {
        double lo = samples.front().touch_time_s, hi = lo;
        for (const auto& smp : samples) lo = std::min(lo, smp.touch_time_s), hi = std::max(hi, smp.touch_time_s);
        const double mid = (lo + hi) / 2;
        const double gap = (tf.offset_s + tf.drift_ppm * 1e-6 * mid) - (r.events.offset_s + r.events.drift_ppm * 1e-6 * mid);
        const double se = std::hypot(tf.offset_se_s, r.events.offset_se_s);
        if (std::abs(gap) > o.trajectory_agreement_se * se) {
          tf.ok = false;
          tf.reason = fmt::format("disagrees with the event clock by {:+.2f} ms mid-log ({:.1f} combined standard errors)",
                                  gap * 1e3, std::abs(gap) / se);
        }
      }
      if (!tf.ok) {
        if (round == 0) {
          r.trajectory = tf;
          LogWarn("{}: no trajectory refinement ({}); the {} clock stands", context, tf.reason, r.clock_source);
        }
        break;
      }
      r.trajectory = tf;
      r.clock.offset_s = tf.offset_s;
      r.clock.drift_ppm = tf.drift_ppm;
      if (to.fit_drift) {
        r.clock.line_drift_ppm = tf.drift_ppm;
        r.clock.drift_se_ppm = tf.drift_se_ppm;
      }
      r.clock_source = "trajectory";
      if (estimate_inplane) {
        // mocap_from_tablet_new = mocap_from_tablet * [R(rotation), translation] in the plane.
        const Eigen::Matrix3d rz = RotationZyx(tf.rotation_rad, 0.0, 0.0);
        r.tablet.mocap_from_tablet_t_cm += r.tablet.mocap_from_tablet_r * Eigen::Vector3d(tf.translation_cm.x(), tf.translation_cm.y(), 0.0);
        r.tablet.mocap_from_tablet_r = r.tablet.mocap_from_tablet_r * rz;
      }
    }
    if (r.clock_source == "trajectory") {
      LogInfo("{}: clock at t_touch = {:.2f} s (inside the data): offset {:+.5f} +- {:.5f} s", d.name,
              r.trajectory.reference_touch_time_s, r.trajectory.reference_offset_s, r.trajectory.reference_offset_se_s);
      LogInfo("{}: trajectory clock offset {:+.5f} +- {:.5f} s, drift {:+.2f} +- {:.2f} ppm ({} of {} touch samples moving, "
              "{} clusters, residual sigma {:.2f} mm)",
              d.name, r.clock.offset_s, r.trajectory.offset_se_s, r.clock.drift_ppm, r.trajectory.drift_se_ppm,
              r.trajectory.moving_samples, r.trajectory.used_samples, r.trajectory.clusters, r.trajectory.robust_sigma_mm);
    }
  }

  if (r.clock_source == "trajectory") {
    r.reference_touch_time_s = r.trajectory.reference_touch_time_s;
    r.reference_offset_se_s = r.trajectory.reference_offset_se_s;
  } else if (r.clock_source == "events" && !r.events.touch_time_s.empty()) {
    // The event fit reports its SE at t_touch = 0, an upper bound at its events' mean time.
    for (double t : r.events.touch_time_s) r.reference_touch_time_s += t;
    r.reference_touch_time_s /= static_cast<double>(r.events.touch_time_s.size());
    r.reference_offset_se_s = r.events.offset_se_s;
  }
  r.reference_offset_s = r.clock.offset_s + r.clock.drift_ppm * 1e-6 * r.reference_touch_time_s;

  // ---- frames: pose in T, labels ----
  const int nd = model.num_dofs();
  Eigen::MatrixXd qt(n, nd);
  for (int i = 0; i < n; ++i)
    if (kin.valid[static_cast<std::size_t>(i)]) qt.row(i) = RootToTablet(r.tablet, kin.q.row(i).transpose()).transpose();
  struct Sample {
    int row, contact_id, frame_label;
    double x_in, y_in;
  };
  std::vector<Sample> samples;
  std::vector<std::vector<double>> tip_dist;  // per sample, distance to each finger (cm)
  std::vector<std::vector<double>> tip_height;
  std::vector<int> rows_frame;
  std::vector<Eigen::VectorXd> rows_pose;
  for (std::size_t k = 0; k < touch.frames.size(); ++k) {
    const auto& fr = touch.frames[k];
    const double x = mocap_time(fr.time_s) * rec.rate_hz;
    if (x < 0 || x > n - 1) {
      ++r.frames_outside;
      continue;
    }
    const int i0 = std::min(static_cast<int>(std::floor(x)), n - 1), i1 = std::min(i0 + 1, n - 1);
    if (!kin.valid[static_cast<std::size_t>(i0)] || !kin.valid[static_cast<std::size_t>(i1)]) {
      ++r.frames_dropped_invalid;
      continue;
    }
    if (!d.trials.empty() && !TrialAt(d.trials, mocap_time(fr.time_s))) {
      ++r.frames_outside_trials;
      continue;
    }
    const double w = x - i0;
    Eigen::VectorXd q = qt.row(i0).transpose();
    for (int j = 0; j < nd; ++j) {
      const double a = qt(i0, j), b = qt(i1, j);
      q[j] = model.wrap_mask()[static_cast<std::size_t>(j)] ? WrapAngleRad(a + w * WrapAngleRad(b - a)) : a + w * (b - a);
    }
    const int row = static_cast<int>(rows_frame.size());
    rows_frame.push_back(static_cast<int>(k));
    rows_pose.push_back(q);
    if (fr.contacts.empty()) continue;
    kinematics::ForwardKinematics(model, q, &data);
    const Eigen::RowVector3d wrist = q.head<3>().transpose();
    data.fingertip_world = (r.marker_scale * (data.fingertip_world.rowwise() - wrist)).rowwise() + wrist;
    std::size_t use = fr.contacts.size();
    if (use > static_cast<std::size_t>(kNumFingers)) {
      r.labels.extra_contacts += static_cast<int>(use) - kNumFingers;
      use = kNumFingers;
    }
    Eigen::MatrixXd cost(static_cast<Eigen::Index>(use), kNumFingers);
    for (std::size_t j = 0; j < use; ++j) {
      const Eigen::Vector3d p(fr.contacts[j].x_in * kCmPerInch, fr.contacts[j].y_in * kCmPerInch, 0.0);
      for (int f = 0; f < kNumFingers; ++f)
        cost(static_cast<Eigen::Index>(j), f) = (data.fingertip_world.row(f).transpose() - p).norm();
    }
    const std::vector<int> a = AssignMinCost(cost);
    for (std::size_t j = 0; j < use; ++j) {
      samples.push_back({row, fr.contacts[j].contact_id, a[j], fr.contacts[j].x_in, fr.contacts[j].y_in});
      std::vector<double> dist(kNumFingers), h(kNumFingers);
      for (int f = 0; f < kNumFingers; ++f) {
        dist[static_cast<std::size_t>(f)] = cost(static_cast<Eigen::Index>(j), f);
        h[static_cast<std::size_t>(f)] = -data.fingertip_world(f, 2);
      }
      tip_dist.push_back(dist);
      tip_height.push_back(h);
    }
  }
  // A contact is one finger for its whole life: majority vote of the per-frame assignments.
  std::map<int, std::array<int, kNumFingers>> votes;
  for (const auto& s : samples) {
    auto [it, inserted] = votes.try_emplace(s.contact_id, std::array<int, kNumFingers>{});
    (void)inserted;
    ++it->second[static_cast<std::size_t>(s.frame_label)];
  }
  std::map<int, int> majority;
  int stable = 0;
  for (const auto& [id, v] : votes) {
    majority[id] = static_cast<int>(std::max_element(v.begin(), v.end()) - v.begin());
    stable += std::count_if(v.begin(), v.end(), [](int c) { return c > 0; }) == 1;
  }
  const int rows = static_cast<int>(rows_frame.size());
  r.touch_in.setConstant(rows, 10, -1.0);
  r.contact.setZero(rows, kNumFingers);
  r.contact_id.setConstant(rows, kNumFingers, -1);
  r.pose.resize(rows, nd);
  r.wrist_cm.resize(rows, 3);
  std::vector<int> row_contacts;
  for (int i = 0; i < rows; ++i) {
    const auto& fr = touch.frames[static_cast<std::size_t>(rows_frame[static_cast<std::size_t>(i)])];
    r.touch_time_s.push_back(fr.time_s);
    r.time_s.push_back(mocap_time(fr.time_s));
    row_contacts.push_back(static_cast<int>(fr.contacts.size()));
    r.pose.row(i) = rows_pose[static_cast<std::size_t>(i)].transpose();
    r.wrist_cm.row(i) = rows_pose[static_cast<std::size_t>(i)].head<3>().transpose();
  }
  r.trials = d.trials.empty() ? SegmentTrialsByGaps(r.time_s, row_contacts, d.sync.trial_gap_s)
                              : TrialsFromTable(r.time_s, d.trials);
  r.trial = r.trials.trial;
  if (!d.trials.empty()) {
    for (std::size_t t = 0; t < r.trials.rows.size(); ++t)
      if (r.trials.rows[t] == 0)
        LogWarn("{}: trial \"{}\" ({:.3f} .. {:.3f} s) holds no synchronised frame", d.descriptor_path.string(),
                r.trials.names[t], r.trials.begin_s[t], r.trials.end_s[t]);
  }
  double dist_sum = 0;
  int agree = 0, in_contact = 0;
  for (std::size_t b = 0; b < samples.size();) {
    std::size_t e = b;
    while (e < samples.size() && samples[e].row == samples[b].row) ++e;
    std::array<int, kNumFingers> used{};
    bool conflict = false;
    for (std::size_t s = b; s < e; ++s) conflict = conflict || used[static_cast<std::size_t>(majority[samples[s].contact_id])]++ > 0;
    if (conflict) ++r.labels.conflicts;
    for (std::size_t s = b; s < e; ++s) {
      const int f = conflict ? samples[s].frame_label : majority[samples[s].contact_id];
      const int row = samples[s].row;
      r.touch_in(row, 2 * f) = samples[s].x_in;
      r.touch_in(row, 2 * f + 1) = samples[s].y_in;
      r.contact(row, f) = 1;
      r.contact_id(row, f) = samples[s].contact_id;
      agree += f == samples[s].frame_label;
      dist_sum += tip_dist[s][static_cast<std::size_t>(f)];
      in_contact += tip_height[s][static_cast<std::size_t>(f)] < thr_cm;
    }
    b = e;
  }
  const double ns = std::max<double>(1.0, static_cast<double>(samples.size()));
  r.labels.samples = static_cast<int>(samples.size());
  r.labels.contacts = static_cast<int>(votes.size());
  r.labels.agreement = agree / ns;
  r.labels.stable_contacts = votes.empty() ? 0.0 : static_cast<double>(stable) / static_cast<double>(votes.size());
  r.labels.mean_distance_mm = kMmPerCm * dist_sum / ns;
  r.labels.in_contact_fraction = in_contact / ns;
  r.dof_names = model.dof_names();
  for (int j = 0; j < nd; ++j) r.dof_units.push_back(model.angular_mask()[static_cast<std::size_t>(j)] ? "rad" : "cm");
  if (rows == 0)
    throw InputError::At(context, "synchronised frames", "touch frames inside the motion capture with a valid pose",
                         fmt::format("none ({} outside, {} next to invalid mocap frames)", r.frames_outside,
                                     r.frames_dropped_invalid));
  return r;
}

void ValidateSession(const SyncResult& r) {
  const auto n = static_cast<Eigen::Index>(r.time_s.size());
  auto fail = [](const std::string& what, const std::string& got) {
    throw InputError::At("handpose.session (before writing)", what, "the documented invariants", got);
  };
  if (r.touch_in.rows() != n || r.touch_in.cols() != 10) fail("touch_in", "wrong shape");
  if (r.contact.rows() != n || r.contact.cols() != 5) fail("contact", "wrong shape");
  if (r.contact_id.rows() != n || r.contact_id.cols() != 5) fail("contact_id", "wrong shape");
  if (r.pose.rows() != n || r.pose.cols() != static_cast<Eigen::Index>(r.dof_names.size())) fail("pose", "wrong shape");
  if (r.dof_units.size() != r.dof_names.size()) fail("dof_units", "wrong size");
  if (r.wrist_cm.rows() != n || r.wrist_cm.cols() != 3) fail("wrist_cm", "wrong shape");
  if (static_cast<Eigen::Index>(r.trial.size()) != n) fail("trial", "wrong size");
  if (!r.touch_in.allFinite() || !r.pose.allFinite() || !r.wrist_cm.allFinite()) fail("per-frame data", "NaN/inf");
  for (Eigen::Index i = 0; i < n; ++i) {
    if (!std::isfinite(r.time_s[static_cast<std::size_t>(i)]) || (i > 0 && !(r.time_s[static_cast<std::size_t>(i)] > r.time_s[static_cast<std::size_t>(i - 1)])))
      fail(fmt::format("time_s[{}]", i), "not strictly increasing");
    if (r.trial[static_cast<std::size_t>(i)] < 0 || (i > 0 && r.trial[static_cast<std::size_t>(i)] < r.trial[static_cast<std::size_t>(i - 1)]))
      fail(fmt::format("trial[{}]", i), "negative or decreasing");
    for (int f = 0; f < 5; ++f) {
      const bool lifted = r.touch_in(i, 2 * f) == -1.0 && r.touch_in(i, 2 * f + 1) == -1.0;
      const bool on = r.contact(i, f) == 1;
      if (r.contact(i, f) != 0 && r.contact(i, f) != 1) fail(fmt::format("contact[{}, {}]", i, f), "not 0/1");
      if (on == lifted || on != (r.contact_id(i, f) >= 0))
        fail(fmt::format("frame {} finger {}", i, f), "contact, touch_in and contact_id disagree");
    }
  }
  for (double v : {r.clock.offset_s, r.clock.drift_ppm, r.clock.mismatch_min, r.clock.global.margin, r.labels.agreement})
    if (!std::isfinite(v)) fail("/sync", "NaN");
}

void WriteSyncedSession(const fs::path& path, const SessionDescriptor& d, const SyncResult& r,
                        const Provenance& provenance) {
  ValidateSession(r);
  io::H5Writer h5(path, io::kSessionFormat, io::kSessionFormatVersion);
  h5.WriteProvenance(provenance);
  h5.SetAttr("/", "subject", d.subject);
  h5.SetAttr("/", "hand", d.hand);
  h5.SetAttr("/", "name", d.name);
  h5.WriteVector("time_s", r.time_s, "s");
  h5.WriteMatrix("touch_in", r.touch_in, "in");
  h5.WriteMatrix("contact", r.contact);
  h5.WriteMatrix("contact_id", r.contact_id);
  h5.WriteMatrix("pose", r.pose, "see dof_units");
  h5.WriteStrings("dof_names", r.dof_names);
  h5.WriteStrings("dof_units", r.dof_units);
  h5.WriteMatrix("wrist_cm", r.wrist_cm, "cm");
  h5.WriteVector("trial", r.trial);
  // Extensions (docs/data-format.md, handpose.session).
  h5.WriteVector("touch_time_s", r.touch_time_s, "s");
  h5.WriteScalar("sync/offset_s", r.clock.offset_s, "s");
  h5.WriteScalar("sync/drift_ppm", r.clock.drift_ppm, "ppm");
  h5.WriteScalar("sync/mismatch_min", r.clock.mismatch_min, "1");
  h5.WriteScalar("sync/margin", r.clock.global.margin, "1");
  h5.WriteScalar("sync/label_agreement", r.labels.agreement, "1");
  h5.WriteScalar("sync/coarse_offset_s", r.coarse_offset_s, "s");
  h5.WriteScalar("sync/second_best_offset_s", r.clock.global.second_offset_s, "s");
  h5.WriteScalar("sync/contact_threshold_mm", r.contact_threshold_mm, "mm");
  h5.WriteScalar("sync/drift_se_ppm", r.clock.drift_se_ppm, "ppm");
  if (r.events.ok) {  // the event clock fit (docs/sync.md §4)
    h5.WriteScalar("sync/events/offset_se_s", r.events.offset_se_s, "s");
    h5.WriteScalar("sync/events/line_drift_ppm", r.events.line_drift_ppm, "ppm");
    h5.WriteScalar("sync/events/begin_intercept_s", r.events.begin_intercept_s, "s");
    h5.WriteScalar("sync/events/end_intercept_s", r.events.end_intercept_s, "s");
    h5.WriteScalar("sync/events/residual_sigma_ms", r.events.robust_sigma_ms, "ms");
    h5.WriteScalar("sync/events/threshold_mm", r.event_threshold_mm, "mm");
    h5.SetAttr("sync/events", "matched_touch_downs", r.events.matched_begins);
    h5.SetAttr("sync/events", "matched_lift_offs", r.events.matched_ends);
    h5.SetAttr("sync/events", "clusters", r.events.clusters);
    h5.SetAttr("sync/events", "tip_marker_fingers", r.event_marker_fingers);
  }
  h5.SetAttr("sync", "clock_source", r.clock_source);
  h5.WriteScalar("sync/reference_touch_time_s", r.reference_touch_time_s, "s");
  h5.WriteScalar("sync/reference_offset_s", r.reference_offset_s, "s");
  h5.WriteScalar("sync/reference_offset_se_s", r.reference_offset_se_s, "s");
  if (r.trajectory.ok) {  // the trajectory clock fit (docs/sync.md §5)
    h5.WriteScalar("sync/trajectory/offset_se_s", r.trajectory.offset_se_s, "s");
    h5.WriteScalar("sync/trajectory/drift_se_ppm", r.trajectory.drift_se_ppm, "ppm");
    h5.WriteScalar("sync/trajectory/residual_sigma_mm", r.trajectory.robust_sigma_mm, "mm");
    Eigen::Matrix<double, 5, 2> offsets;
    for (int f = 0; f < 5; ++f) offsets.row(f) = r.trajectory.finger_offset_cm[static_cast<std::size_t>(f)].transpose() * kMmPerCm;
    h5.WriteMatrix("sync/trajectory/finger_offset_mm", offsets, "mm");
    h5.SetAttr("sync/trajectory", "samples", r.trajectory.used_samples);
    h5.SetAttr("sync/trajectory", "moving_samples", r.trajectory.moving_samples);
    h5.SetAttr("sync/trajectory", "clusters", r.trajectory.clusters);
    h5.SetAttr("sync/trajectory", "tip_marker_fingers", r.trajectory_marker_fingers);
  }
  h5.WriteStrings("sync/trials/names", r.trials.names);
  h5.WriteVector("sync/trials/begin_s", r.trials.begin_s, "s");
  h5.WriteVector("sync/trials/end_s", r.trials.end_s, "s");
  h5.WriteVector("sync/trials/frames", r.trials.rows);
  h5.SetAttr("sync/trials", "source", r.trials.source);
  h5.SetAttr("sync/counts", "frames_outside_trials", r.frames_outside_trials);
  const MismatchCurve& c = r.clock.global.curve;
  std::vector<double> frac(static_cast<std::size_t>(c.size()));
  for (int i = 0; i < c.size(); ++i) frac[static_cast<std::size_t>(i)] = c.Fraction(i);
  h5.WriteVector("sync/mismatch_curve", frac, "1");
  h5.WriteScalar("sync/mismatch_curve_first_offset_s", static_cast<double>(c.first_offset_ms) / 1000.0, "s");
  h5.WriteScalar("sync/mismatch_curve_step_s", 0.001, "s");
  h5.WriteVector("sync/drift_window_center_s", r.clock.window_center_s, "s");
  h5.WriteVector("sync/drift_window_offset_s", r.clock.window_offset_s, "s");
  h5.WriteMatrix("sync/mocap_from_tablet_rotation", r.tablet.mocap_from_tablet_r);
  h5.WriteVector("sync/mocap_from_tablet_translation_mm", r.tablet.mocap_from_tablet_t_cm * kMmPerCm, "mm");
  h5.SetAttr("sync", "tablet_source", r.tablet_source);
  h5.SetAttr("sync", "pose_source", r.pose_source);
  h5.WriteScalar("sync/tablet_similarity_scale", r.similarity_scale, "1");
  h5.WriteScalar("sync/tablet_fit_rms_mm", r.tablet_fit_rms_mm, "mm");
  h5.WriteScalar("sync/labels/stable_contacts", r.labels.stable_contacts, "1");
  h5.WriteScalar("sync/labels/mean_distance_mm", r.labels.mean_distance_mm, "mm");
  h5.WriteScalar("sync/labels/in_contact_fraction", r.labels.in_contact_fraction, "1");
  h5.SetAttr("sync/labels", "samples", r.labels.samples);
  h5.SetAttr("sync/labels", "contacts", r.labels.contacts);
  h5.SetAttr("sync/labels", "conflicts", r.labels.conflicts);
  h5.SetAttr("sync/labels", "extra_contacts_dropped", r.labels.extra_contacts);
  h5.SetAttr("sync/counts", "frames_written", static_cast<std::int64_t>(r.time_s.size()));
  h5.SetAttr("sync/counts", "frames_outside_mocap", r.frames_outside);
  h5.SetAttr("sync/counts", "frames_dropped_invalid_mocap", r.frames_dropped_invalid);
  h5.SetAttr("sync/counts", "mocap_frames", r.mocap_frames);
  h5.SetAttr("sync/counts", "mocap_valid_frames", r.mocap_valid_frames);
  h5.SetAttr("sync/counts", "touch_frames", r.touch_frames);
  if (r.marker_rms_mm.size() > 0) {
    Eigen::VectorXd rms = r.marker_rms_mm;
    for (Eigen::Index i = 0; i < rms.size(); ++i)
      if (!std::isfinite(rms[i])) rms[i] = -1.0;  // sentinel: frame not fitted
    h5.WriteVector("sync/marker_fit/rms_mm", rms, "mm");
    h5.WriteScalar("sync/marker_fit/bone_scale", r.marker_scale, "1");
  }
  h5.Commit();
}

}  // namespace handpose::sync
