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

// The recording with the descriptor's marker prefix taken off its labels.
io::MocapRecording ReadRecording(const SessionDescriptor& d) {
  const std::string mocap_file = d.mocap_file.string();
  io::MocapRecording rec = io::ReadMocap(d.mocap_file);
  rec.CheckInvariants(mocap_file);
  if (!d.marker_prefix.empty()) {
    for (auto& l : rec.marker_labels)
      if (l.rfind(d.marker_prefix, 0) == 0) l = l.substr(d.marker_prefix.size());
  }
  if (!(rec.rate_hz > 0) || rec.num_frames() < 2)
    throw InputError::At(mocap_file, "", "a recording with a frame rate and at least 2 frames",
                         fmt::format("{} frames at {} Hz", rec.num_frames(), rec.rate_hz));
  return rec;
}

// What the stages of SynchronizeSession share: the inputs, the poses and fingertips in the
// mocap frame, the contact signals of the clock search, and the result being filled. The
// stages call the descriptor `d`, the options `o` and the result `r`.
struct SessionWork {
  // Reads the hand model, then the recording, then the touch log (the first bad one throws).
  SessionWork(const SessionDescriptor& descriptor_in, const SyncOptions& options_in)
      : descriptor(descriptor_in),
        options(options_in),
        mocap_file(descriptor_in.mocap_file.string()),
        touch_file(descriptor_in.touch_file.string()),
        model(kinematics::HandModel::FromToml(descriptor_in.hand_model_path)),
        recording(ReadRecording(descriptor_in)),
        touch(ReadTouch(descriptor_in)),
        num_frames(recording.num_frames()),
        model_data(model),
        context(fmt::format("{} + {}", mocap_file, touch_file)) {
    const SessionDescriptor& d = descriptor;
    result.inputs = {d.descriptor_path, d.mocap_file, d.touch_file, d.hand_model_path};
    result.mocap_frames = num_frames;
    result.touch_frames = static_cast<int>(touch.frames.size());
  }

  // The mocap time of a touch time under the current clock offset. The scale is the one of
  // the clock search (counts or events): the trajectory fit moves the offset, not this scale.
  double MocapTime(double t_touch_s) const { return result.clock.offset_s + touch_to_mocap_scale * t_touch_s; }

  const SessionDescriptor& descriptor;
  const SyncOptions& options;
  const std::string mocap_file, touch_file;
  const kinematics::HandModel model;
  const io::MocapRecording recording;
  const io::TouchLog touch;
  const int num_frames;  // of the recording
  Kin kin;
  kinematics::HandModelData model_data;  // the forward kinematics' workspace
  const std::string context;  // "mocap file + touch file", for messages
  // The tablet plane was fitted to the fingertips: its in-plane pose is fitted too.
  bool estimate_inplane = false;
  // Contact signals of the clock search (§3).
  std::vector<double> mocap_time_s;                                  // per mocap frame
  std::vector<Eigen::Matrix<double, kNumFingers, 1>> tip_height_cm;  // per mocap frame (valid frames only)
  std::vector<double> touch_time_s;                                  // per touch frame
  std::vector<int> touch_contacts;                                   // per touch frame
  OffsetOptions offset_options;
  double contact_height_cm = 0.0;  // the descriptor's contact height
  bool count_drift = false;        // whether the count search fits the drift
  double touch_to_mocap_scale = 1.0;  // 1 + drift of the clock search
  SyncResult result;
};

// ---- §1 poses in the mocap frame ----

// The poses (kin.q): the recording's joint-angle model outputs, else fitted to its markers.
void ReadOrFitPoses(SessionWork& w) {
  const SessionDescriptor& d = w.descriptor;
  const SyncOptions& o = w.options;
  SyncResult& r = w.result;
  const kinematics::HandModel& model = w.model;
  const io::MocapRecording& rec = w.recording;
  const int n = w.num_frames;
  const bool want_markers = d.pose_source == PoseSource::kMarkers;
  if (want_markers ||
      !PosesFromModelOutputs(model, rec, w.mocap_file, d.pose_source == PoseSource::kModelOutputs, &w.kin.q)) {
    const MarkerMap map = o.marker_map.empty() ? MarkerMapFromModel(model, rec.marker_labels, d.marker_map)
                                               : ReadMarkerMap(o.marker_map, model);
    if (!o.marker_map.empty()) r.inputs.push_back(o.marker_map);
    bool has_tips = false;
    for (const auto& e : map.entries) {
      for (const auto& tip : model.fingertips()) has_tips = has_tips || e.joint == tip.joint;
    }
    if (!has_tips)
      throw InputError::At(w.mocap_file, "markers", "fingertip (distal segment) markers or joint-angle model outputs",
                           fmt::format("{} mapped markers, none on a distal segment", map.entries.size()));
    const MarkerFitResult fit = FitMarkers(model, rec, map, o.marker_fit);
    w.kin.q.setConstant(n, model.num_dofs(), std::numeric_limits<double>::quiet_NaN());
    for (int i = 0; i < n; ++i)
      if (fit.poses[static_cast<std::size_t>(i)].size() == model.num_dofs()) w.kin.q.row(i) = fit.poses[static_cast<std::size_t>(i)].transpose();
    r.pose_source = "markers";
    r.marker_rms_mm = fit.rms_mm;
    r.marker_scale = fit.scale;
  } else {
    r.pose_source = "model_outputs";
  }
}

// Tip markers of the trajectory fit: recording index and skeleton offset of each finger's
// distal-segment marker.
struct TipMarkers {
  std::array<int, kNumFingers> index{};                    // -1: the finger has none
  std::array<Eigen::Vector3d, kNumFingers> lever_cm{};     // fingertip site minus marker site (distal frame)
};

TipMarkers FindTrajectoryTipMarkers(SessionWork& w) {
  const SessionDescriptor& d = w.descriptor;
  const SyncOptions& o = w.options;
  const kinematics::HandModel& model = w.model;
  const io::MocapRecording& rec = w.recording;
  TipMarkers tip_markers;
  tip_markers.index.fill(-1);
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
      tip_markers.index[static_cast<std::size_t>(f)] = static_cast<int>(*idx);
      tip_markers.lever_cm[static_cast<std::size_t>(f)] = tip.offset_cm - it->offset_cm;
      ++w.result.trajectory_marker_fingers;
    }
  }
  return tip_markers;
}

// Fingertips of every frame with a pose by forward kinematics, the trajectory fit's
// fingertip paths and distal-segment rotations (kin); returns the fingertips of all
// valid frames (the tablet plane's points).
std::vector<Eigen::Vector3d> PoseFingertips(SessionWork& w, const TipMarkers& tip_markers) {
  const SyncOptions& o = w.options;
  SyncResult& r = w.result;
  const kinematics::HandModel& model = w.model;
  const io::MocapRecording& rec = w.recording;
  const int n = w.num_frames;
  Kin& kin = w.kin;
  kinematics::HandModelData& data = w.model_data;
  kin.valid.assign(static_cast<std::size_t>(n), false);
  kin.tips.resize(static_cast<std::size_t>(n));
  kin.paths.assign(static_cast<std::size_t>(n),
                   Eigen::Matrix<double, kNumFingers, 3>::Constant(std::numeric_limits<double>::quiet_NaN()));
  if (o.refine_trajectories) kin.segment_r.resize(static_cast<std::size_t>(n));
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
      const int m = tip_markers.index[static_cast<std::size_t>(f)];
      if (m < 0) {
        kin.paths[static_cast<std::size_t>(i)].row(f) = kin.tips[static_cast<std::size_t>(i)].row(f);
      } else if (rec.visible(i, m)) {
        const Eigen::Matrix3d rot = data.joint_world[static_cast<std::size_t>(model.fingertips()[static_cast<std::size_t>(f)].joint)].linear();
        kin.paths[static_cast<std::size_t>(i)].row(f) =
            (rec.positions_mm[static_cast<std::size_t>(i)].col(m) / kMmPerCm + r.marker_scale * rot * tip_markers.lever_cm[static_cast<std::size_t>(f)]).transpose();
      }
    }
    for (int f = 0; f < kNumFingers; ++f) all_tips.emplace_back(kin.tips[static_cast<std::size_t>(i)].row(f).transpose());
    ++r.mocap_valid_frames;
  }
  if (r.mocap_valid_frames < 2)
    throw InputError::At(w.mocap_file, "poses", "at least 2 frames with a complete pose",
                         fmt::format("{} of {}", r.mocap_valid_frames, n));
  return all_tips;
}

// §1: poses and fingertips in the mocap frame; returns the fingertips of all valid frames.
std::vector<Eigen::Vector3d> FitPosesInMocap(SessionWork& w) {
  ReadOrFitPoses(w);
  const TipMarkers tip_markers = FindTrajectoryTipMarkers(w);
  return PoseFingertips(w, tip_markers);
}

// ---- §2 tablet plane ----

// Mean position (cm, mocap frame) of a marker over its visible frames.
Eigen::Vector3d MeanMarkerPositionCm(const SessionWork& w, const std::string& label) {
  const io::MocapRecording& rec = w.recording;
  const auto idx = rec.MarkerIndex(label);
  if (!idx) throw InputError::At(w.mocap_file, "tablet.corner_markers", "marker " + label, "no such label");
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  int cnt = 0;
  for (int i = 0; i < w.num_frames; ++i)
    if (rec.visible(i, *idx)) sum += rec.positions_mm[static_cast<std::size_t>(i)].col(*idx), ++cnt;
  if (cnt == 0) throw InputError::At(w.mocap_file, "marker " + label, "visible samples", "none");
  return sum / cnt / kMmPerCm;
}

// §2: the tablet pose from the descriptor (rotation and translation, or corner markers),
// else the contact plane through the fingertips (its in-plane pose follows in §4a).
void FitTabletPlane(SessionWork& w, const std::vector<Eigen::Vector3d>& all_tips) {
  const SessionDescriptor& d = w.descriptor;
  const SyncOptions& o = w.options;
  SyncResult& r = w.result;
  if (d.tablet && d.tablet->rotation_zyx_deg) {
    const auto& a = *d.tablet->rotation_zyx_deg;
    const auto& t = *d.tablet->translation_mm;
    r.tablet.mocap_from_tablet_r = RotationZyx(a[0] * kRadPerDeg, a[1] * kRadPerDeg, a[2] * kRadPerDeg);
    r.tablet.mocap_from_tablet_t_cm = Eigen::Vector3d(t[0], t[1], t[2]) / kMmPerCm;
    r.tablet_source = "descriptor";
  } else if (d.tablet) {
    std::array<Eigen::Vector3d, 3> corners_cm;
    for (int k = 0; k < 3; ++k)
      corners_cm[static_cast<std::size_t>(k)] = MeanMarkerPositionCm(w, d.tablet->corner_markers[static_cast<std::size_t>(k)]);
    r.tablet = TabletFromCorners(corners_cm[0], corners_cm[1], corners_cm[2]);
    r.tablet_source = "corner_markers";
  } else {
    r.plane = FitContactPlane(all_tips, o.plane_inlier_mm, o.seed, w.mocap_file);
    r.tablet = TabletFromPlane(r.plane, Eigen::Matrix2d::Identity(), Eigen::Vector2d::Zero());
    LogDebug("{}: tablet plane through ({:.2f}, {:.2f}, {:.2f}) cm, normal into the tablet ({:.4f}, {:.4f}, {:.4f}), "
             "{} of {} fingertip positions within {} mm (RMS {:.2f} mm)",
             d.name, r.plane.point_cm.x(), r.plane.point_cm.y(), r.plane.point_cm.z(), r.plane.into.x(),
             r.plane.into.y(), r.plane.into.z(), r.plane.inliers, all_tips.size(), o.plane_inlier_mm, r.plane.rms_mm);
    r.tablet_source = "estimated";
    w.estimate_inplane = true;
  }
}

// ---- §3-4 clock search: contact counts, contact-time-matched threshold, contact events ----

// Mocap frame times, fingertip heights over the tablet, touch frame times and contact counts.
void ComputeContactSignals(SessionWork& w) {
  const int n = w.num_frames;
  w.mocap_time_s.resize(static_cast<std::size_t>(n));
  w.tip_height_cm.resize(static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i) {
    w.mocap_time_s[static_cast<std::size_t>(i)] = i / w.recording.rate_hz;
    if (!w.kin.valid[static_cast<std::size_t>(i)]) continue;
    for (int f = 0; f < kNumFingers; ++f)
      w.tip_height_cm[static_cast<std::size_t>(i)][f] =
          w.result.tablet.Height(w.kin.tips[static_cast<std::size_t>(i)].row(f).transpose());
  }
  for (const auto& fr : w.touch.frames) {
    w.touch_time_s.push_back(fr.time_s);
    w.touch_contacts.push_back(static_cast<int>(fr.contacts.size()));
  }
}

// Per mocap frame, the fingertips lower than the threshold (-1: no pose).
std::vector<int> MocapContactCounts(const SessionWork& w, double threshold_cm) {
  std::vector<int> c(static_cast<std::size_t>(w.num_frames), -1);
  for (int i = 0; i < w.num_frames; ++i) {
    if (!w.kin.valid[static_cast<std::size_t>(i)]) continue;
    c[static_cast<std::size_t>(i)] = static_cast<int>((w.tip_height_cm[static_cast<std::size_t>(i)].array() < threshold_cm).count());
  }
  return c;
}

// §3: the offset search on the contact counts at the descriptor's contact height.
void SearchCountClock(SessionWork& w) {
  const SessionDescriptor& d = w.descriptor;
  const SyncOptions& o = w.options;
  SyncResult& r = w.result;
  w.offset_options.max_offset_s = d.sync.max_offset_s;
  w.offset_options.min_overlap_s = d.sync.min_overlap_s;
  w.offset_options.basin_halfwidth_s = o.basin_halfwidth_s;
  w.offset_options.min_margin = o.min_margin;
  w.contact_height_cm = d.sync.contact_height_mm / kMmPerCm;
  // With the event refinement the drift comes from the events; the count windows'
  // drift is only the fallback when too few events match.
  w.count_drift = d.sync.fit_drift && !o.refine_events;
  r.clock = FitClock(w.mocap_time_s, MocapContactCounts(w, w.contact_height_cm), w.touch_time_s, w.touch_contacts,
                     w.offset_options, w.count_drift, o.drift, w.context);
  r.coarse_offset_s = r.clock.offset_s;
  r.contact_threshold_mm = d.sync.contact_height_mm;
}

// The count search again within +-2 s of the full window's offset, keeping the full
// window's margin, runner-up and curve (ambiguity is judged on the full window).
ClockFit RefitCountClockNearby(const SessionWork& w, double threshold_cm, bool fit_drift) {
  const SyncResult& r = w.result;
  OffsetOptions fine = w.offset_options;
  fine.center_s = r.clock.global.offset_s;
  fine.max_offset_s = std::min(w.offset_options.max_offset_s, 2.0);
  ClockFit refit = FitClock(w.mocap_time_s, MocapContactCounts(w, threshold_cm), w.touch_time_s, w.touch_contacts,
                            fine, fit_drift, w.options.drift, w.context);
  refit.global.margin = r.clock.global.margin;
  refit.global.second_offset_s = r.clock.global.second_offset_s;
  refit.global.curve = r.clock.global.curve;
  return refit;
}

// The level (cm, at most the contact height) at which the mocap's finger-contact time over
// the overlap equals the touch log's under the current clock; 0 when there is none.
double ContactTimeMatchedLevelCm(const SessionWork& w) {
  const SyncResult& r = w.result;
  const double scale = 1.0 + r.clock.drift_ppm * 1e-6;
  double touch_contact_s = 0;  // contact-seconds of the touch log inside the mocap
  std::vector<double> overlap_heights_cm;
  double overlap_begin_s = 1e300, overlap_end_s = -1e300;  // mocap clock
  for (std::size_t k = 0; k + 1 < w.touch_time_s.size(); ++k) {
    const double a = r.clock.offset_s + scale * w.touch_time_s[k], b = r.clock.offset_s + scale * w.touch_time_s[k + 1];
    if (a < 0 || b > w.mocap_time_s.back()) continue;
    touch_contact_s += (b - a) * w.touch_contacts[k];
    overlap_begin_s = std::min(overlap_begin_s, a), overlap_end_s = std::max(overlap_end_s, b);
  }
  for (int i = 0; i < w.num_frames; ++i) {
    const double t = w.mocap_time_s[static_cast<std::size_t>(i)];
    if (!w.kin.valid[static_cast<std::size_t>(i)] || t < overlap_begin_s || t > overlap_end_s) continue;
    for (int f = 0; f < kNumFingers; ++f) overlap_heights_cm.push_back(w.tip_height_cm[static_cast<std::size_t>(i)][f]);
  }
  // The fingertip samples below the level: as many as the touch log's contact time holds.
  const auto below = static_cast<std::size_t>(std::llround(touch_contact_s * w.recording.rate_hz));
  if (overlap_heights_cm.empty() || below == 0 || below >= overlap_heights_cm.size()) return 0.0;
  std::nth_element(overlap_heights_cm.begin(), overlap_heights_cm.begin() + static_cast<std::ptrdiff_t>(below),
                   overlap_heights_cm.end());
  return std::min(w.contact_height_cm, overlap_heights_cm[below]);
}

// §3: the offset search repeated at the contact-time-matched threshold: a fixed threshold
// above the contact height makes every mocap contact longer than its touch, leaving a
// flat-bottomed mismatch curve.
void SearchCountClockAtMatchedLevel(SessionWork& w) {
  SyncResult& r = w.result;
  const double level_cm = ContactTimeMatchedLevelCm(w);
  if (level_cm > 0.0) {
    r.clock = RefitCountClockNearby(w, level_cm, w.count_drift);
    r.contact_threshold_mm = level_cm * kMmPerCm;
  }
}

// Fingertip heights (cm) per mocap frame and finger, NaN where the frame has no pose.
Eigen::MatrixXd TipHeightMatrixCm(const SessionWork& w) {
  Eigen::MatrixXd h(w.num_frames, kNumFingers);
  for (int i = 0; i < w.num_frames; ++i)
    for (int f = 0; f < kNumFingers; ++f)
      h(i, f) = w.kin.valid[static_cast<std::size_t>(i)] ? w.tip_height_cm[static_cast<std::size_t>(i)][f]
                                                         : std::numeric_limits<double>::quiet_NaN();
  return h;
}

// Timing heights of the local-level re-timing: a finger's tip marker where the recording
// has one (its noise is the camera system's, independent from frame to frame), else the
// posed fingertip.
Eigen::MatrixXd TimingHeightsCm(SessionWork& w, const Eigen::MatrixXd& tip_heights_cm) {
  const SyncOptions& o = w.options;
  SyncResult& r = w.result;
  const kinematics::HandModel& model = w.model;
  const io::MocapRecording& rec = w.recording;
  Eigen::MatrixXd timing = tip_heights_cm;
  if (o.event_tip_markers && !rec.marker_labels.empty()) {
    const MarkerMap map = MarkerMapFromModel(model, rec.marker_labels, w.descriptor.marker_map);
    for (int f = 0; f < kNumFingers; ++f) {
      const auto it = std::find_if(map.entries.begin(), map.entries.end(), [&](const MarkerMapEntry& e) {
        return e.joint == model.fingertips()[static_cast<std::size_t>(f)].joint;
      });
      if (it == map.entries.end()) continue;
      const auto idx = rec.MarkerIndex(it->label);
      if (!idx) continue;
      for (int i = 0; i < w.num_frames; ++i)
        timing(i, f) = rec.visible(i, *idx)
                           ? r.tablet.Height(rec.positions_mm[static_cast<std::size_t>(i)].col(*idx) / kMmPerCm)
                           : std::numeric_limits<double>::quiet_NaN();
      ++r.event_marker_fingers;
    }
  }
  return timing;
}

// The count clock is right to a few ms: an event clock that disagrees by more than the
// matching window in the middle of the log matched the wrong transitions.
void RejectEventClockFarFromCounts(SessionWork& w, const std::vector<ContactEvent>& touch_events) {
  SyncResult& r = w.result;
  const double mid = (touch_events.front().time_s + touch_events.back().time_s) / 2;
  const double gap = r.events.offset_s + r.events.drift_ppm * 1e-6 * mid -
                     (r.clock.offset_s + r.clock.drift_ppm * 1e-6 * mid);
  if (std::abs(gap) > w.options.events.first_window_s) {
    LogWarn("{}: the event clock differs from the contact-count clock by {:+.1f} ms; kept the count clock",
            w.context, gap * 1e3);
    r.events.ok = false;
  }
}

// §4: individual touch-downs and lift-offs against the fingertip threshold crossings, re-timed
// at each fingertip's local contact level; the count clock (with its drift) is the fallback.
void RefineClockWithEvents(SessionWork& w) {
  const SessionDescriptor& d = w.descriptor;
  const SyncOptions& o = w.options;
  SyncResult& r = w.result;
  r.event_threshold_mm = o.event_threshold_mm > 0 ? o.event_threshold_mm : r.contact_threshold_mm;
  const Eigen::MatrixXd tip_heights_cm = TipHeightMatrixCm(w);
  std::vector<std::vector<int>> ids;
  ids.reserve(w.touch.frames.size());
  for (const auto& fr : w.touch.frames) {
    std::vector<int> v;
    for (const auto& c : fr.contacts) v.push_back(c.contact_id);
    ids.push_back(std::move(v));
  }
  EventFitOptions eo = o.events;
  eo.fit_drift = eo.fit_drift && d.sync.fit_drift;
  const std::vector<ContactEvent> mocap_events =
      MocapContactEvents(w.mocap_time_s, tip_heights_cm, r.event_threshold_mm / kMmPerCm,
                         o.event_hysteresis_mm / kMmPerCm, o.event_min_contact_s);
  const std::vector<ContactEvent> touch_events = TouchContactEvents(w.touch_time_s, ids);
  r.events = FitClockToEvents(mocap_events, touch_events, r.clock.offset_s, eo.fit_drift ? 0.0 : r.clock.drift_ppm, eo,
                              w.context);
  if (r.events.ok && o.event_local_level) {
    const Eigen::MatrixXd timing_heights_cm = TimingHeightsCm(w, tip_heights_cm);
    // The first fit's intercepts say where threshold crossings lie relative to the
    // (symmetric) transition; re-time against the resting height there and refit.
    const double shift_b = r.events.begin_intercept_s - r.events.offset_s;
    const double shift_e = r.events.end_intercept_s - r.events.offset_s;
    const EventClockFit refit = FitClockToEvents(
        RetimeMocapEvents(w.mocap_time_s, timing_heights_cm, mocap_events, shift_b, shift_e, o.retime), touch_events,
        r.events.offset_s, eo.fit_drift ? r.events.drift_ppm : r.clock.drift_ppm, eo, w.context);
    if (refit.ok) r.events = refit;
  }
  if (r.events.ok && !touch_events.empty()) RejectEventClockFarFromCounts(w, touch_events);
  if (!r.events.ok && d.sync.fit_drift) r.clock = RefitCountClockNearby(w, r.contact_threshold_mm / kMmPerCm, true);
  if (r.events.ok) {
    r.clock.offset_s = r.events.offset_s;
    r.clock.drift_ppm = r.events.drift_ppm;
    if (eo.fit_drift) {
      r.clock.line_drift_ppm = r.events.line_drift_ppm;
      r.clock.drift_se_ppm = r.events.drift_se_ppm;
    }
  }
}

// §3-4: the clock from the contact counts, then from the individual contact events.
void SearchClock(SessionWork& w) {
  const SyncOptions& o = w.options;
  SyncResult& r = w.result;
  ComputeContactSignals(w);
  SearchCountClock(w);
  if (o.match_contact_time) SearchCountClockAtMatchedLevel(w);
  if (o.refine_events) RefineClockWithEvents(w);
  w.touch_to_mocap_scale = 1.0 + r.clock.drift_ppm * 1e-6;
  LogInfo("{}: clock offset {:+.4f} s, drift {:+.2f} ppm, mismatch {:.4f}, margin {:.4f}", w.descriptor.name,
          r.clock.offset_s, r.clock.drift_ppm, r.clock.mismatch_minimum, r.clock.global.margin);
}

// ---- §4a in-plane tablet pose: touches (T, cm) -> in-contact fingertips (plane coordinates) ----

// Plane coordinates (cm) of a mocap point: along the plane's basis, from its point.
class PlaneCoordinates {
 public:
  explicit PlaneCoordinates(const PlaneFit& plane) : plane_(plane) {
    const auto [e1, e2] = PlaneBasis(plane.into);
    e1_ = e1;
    e2_ = e2;
  }
  Eigen::Vector2d operator()(const Eigen::Vector3d& p) const {
    return Eigen::Vector2d(e1_.dot(p - plane_.point_cm), e2_.dot(p - plane_.point_cm));
  }

 private:
  const PlaneFit& plane_;
  Eigen::Vector3d e1_, e2_;
};

// Touch points (T, cm) and the fingertips (plane coordinates, cm) they are paired with.
struct TouchTipPairs {
  std::vector<Eigen::Vector2d> touch_cm, tip_uv_cm;
};

// Frames whose touch count equals the count of in-contact fingertips: their centroids pair
// up without labels.
TouchTipPairs CentroidPairs(const SessionWork& w, const PlaneCoordinates& uv) {
  const SyncResult& r = w.result;
  TouchTipPairs pairs;
  for (const auto& fr : w.touch.frames) {
    if (fr.contacts.empty()) continue;
    Eigen::Matrix<double, kNumFingers, 3> tips;
    if (!TipsAt(w.kin, w.recording.rate_hz, w.MocapTime(fr.time_s), &tips)) continue;
    Eigen::Vector2d touch_sum_cm = Eigen::Vector2d::Zero(), tip_sum_uv_cm = Eigen::Vector2d::Zero();
    int in = 0;
    for (int f = 0; f < kNumFingers; ++f) {
      if (r.plane.Height(tips.row(f).transpose()) >= w.contact_height_cm) continue;
      tip_sum_uv_cm += uv(tips.row(f).transpose());
      ++in;
    }
    if (in != static_cast<int>(fr.contacts.size())) continue;
    for (const auto& c : fr.contacts) touch_sum_cm += Eigen::Vector2d(c.x_in, c.y_in) * kCmPerInch;
    pairs.touch_cm.push_back(touch_sum_cm / in);
    pairs.tip_uv_cm.push_back(tip_sum_uv_cm / in);
  }
  return pairs;
}

// Touch-to-fingertip pairs by assignment under the current map (touch T -> plane), pairs
// farther than 3 cm apart left out.
TouchTipPairs AssignedPairs(const SessionWork& w, const PlaneCoordinates& uv, const Eigen::Matrix3d& plane_from_touch) {
  const SyncResult& r = w.result;
  TouchTipPairs pairs;
  for (const auto& fr : w.touch.frames) {
    if (fr.contacts.empty() || fr.contacts.size() > 5) continue;
    Eigen::Matrix<double, kNumFingers, 3> tips;
    if (!TipsAt(w.kin, w.recording.rate_hz, w.MocapTime(fr.time_s), &tips)) continue;
    std::vector<Eigen::Vector2d> cand;
    for (int f = 0; f < kNumFingers; ++f)
      if (r.plane.Height(tips.row(f).transpose()) < w.contact_height_cm) cand.push_back(uv(tips.row(f).transpose()));
    if (cand.size() < fr.contacts.size()) continue;
    Eigen::MatrixXd cost(static_cast<Eigen::Index>(fr.contacts.size()), static_cast<Eigen::Index>(cand.size()));
    std::vector<Eigen::Vector2d> mapped;
    for (std::size_t j = 0; j < fr.contacts.size(); ++j) {
      const Eigen::Vector2d p = Eigen::Vector2d(fr.contacts[j].x_in, fr.contacts[j].y_in) * kCmPerInch;
      mapped.push_back(plane_from_touch.topLeftCorner<2, 2>() * p + plane_from_touch.topRightCorner<2, 1>());
      for (std::size_t c = 0; c < cand.size(); ++c) cost(static_cast<Eigen::Index>(j), static_cast<Eigen::Index>(c)) = (mapped[j] - cand[c]).norm();
    }
    const std::vector<int> a = AssignMinCost(cost);
    for (std::size_t j = 0; j < a.size(); ++j) {
      if (cost(static_cast<Eigen::Index>(j), a[j]) > 3.0) continue;  // cm: not this contact's finger
      pairs.touch_cm.push_back(Eigen::Vector2d(fr.contacts[j].x_in, fr.contacts[j].y_in) * kCmPerInch);
      pairs.tip_uv_cm.push_back(cand[static_cast<std::size_t>(a[j])]);
    }
  }
  return pairs;
}

// The 2-D map touch (T) -> plane coordinates of the pairs (homogeneous 3 x 3), rigid or a similarity.
Eigen::Matrix3d FitTouchToPlane(const TouchTipPairs& pairs, bool with_scaling) {
  const std::size_t count = pairs.touch_cm.size();
  Eigen::MatrixXd a(2, static_cast<Eigen::Index>(count)), b(2, static_cast<Eigen::Index>(count));
  for (std::size_t i = 0; i < count; ++i) a.col(static_cast<Eigen::Index>(i)) = pairs.touch_cm[i], b.col(static_cast<Eigen::Index>(i)) = pairs.tip_uv_cm[i];
  return Eigen::Matrix3d(Eigen::umeyama(a, b, with_scaling));
}

// §4a: the tablet's pose within the fitted plane from the touches and the in-contact fingertips.
void FitInPlanePose(SessionWork& w) {
  const SyncOptions& o = w.options;
  SyncResult& r = w.result;
  const PlaneCoordinates uv(r.plane);
  TouchTipPairs pairs = CentroidPairs(w, uv);
  if (pairs.touch_cm.size() < 10)
    throw InputError::At(w.context, "tablet fit", "at least 10 touch frames whose contact count equals the mocap's",
                         fmt::format("{}", pairs.touch_cm.size()));
  Eigen::Matrix3d plane_from_touch = FitTouchToPlane(pairs, false);
  for (int it = 0; it < o.tablet_iterations; ++it) {
    TouchTipPairs assigned = AssignedPairs(w, uv, plane_from_touch);
    if (assigned.touch_cm.size() < 10) break;
    pairs = std::move(assigned);
    plane_from_touch = FitTouchToPlane(pairs, false);
  }
  const Eigen::Matrix3d similarity = FitTouchToPlane(pairs, true);
  r.similarity_scale = similarity.topLeftCorner<2, 2>().determinant() > 0
                           ? std::sqrt(similarity.topLeftCorner<2, 2>().determinant())
                           : 0.0;
  double ss = 0;
  for (std::size_t i = 0; i < pairs.touch_cm.size(); ++i)
    ss += (plane_from_touch.topLeftCorner<2, 2>() * pairs.touch_cm[i] + plane_from_touch.topRightCorner<2, 1>() -
           pairs.tip_uv_cm[i])
              .squaredNorm();
  r.tablet_fit_rms_mm = kMmPerCm * std::sqrt(ss / static_cast<double>(pairs.touch_cm.size()));
  r.tablet = TabletFromPlane(r.plane, plane_from_touch.topLeftCorner<2, 2>(), plane_from_touch.topRightCorner<2, 1>());
}

// ---- §5 trajectory refinement: touch paths against fingertip paths ----

using ContactLifetimes = std::map<int, std::pair<double, double>>;  // contact id -> first, last frame time (touch clock)

ContactLifetimes ContactLifetimesOf(const io::TouchLog& touch) {
  ContactLifetimes life;
  for (const auto& fr : touch.frames)
    for (const auto& c : fr.contacts) {
      auto [it, inserted] = life.try_emplace(c.contact_id, fr.time_s, fr.time_s);
      if (!inserted) it->second.second = fr.time_s;
    }
  return life;
}

// Labels for the fit: per frame the minimum-distance assignment of the contacts to the five
// (posed) fingertips in T, then each contact's majority finger; samples near their
// contact's first or last frame left out.
std::vector<TrajectorySample> LabelTrajectorySamples(const SessionWork& w, const ContactLifetimes& life) {
  const SyncOptions& o = w.options;
  const SyncResult& r = w.result;
  std::vector<TrajectorySample> out;
  std::vector<char> keep;
  std::vector<int> ids;
  std::map<int, std::array<int, kNumFingers>> votes;
  std::vector<int> frame_label;
  for (const auto& fr : w.touch.frames) {
    if (fr.contacts.empty() || fr.contacts.size() > static_cast<std::size_t>(kNumFingers)) continue;
    Eigen::Matrix<double, kNumFingers, 3> tips;
    if (!TipsAt(w.kin, w.recording.rate_hz, w.MocapTime(fr.time_s), &tips)) continue;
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
      const auto& span = life.at(fr.contacts[j].contact_id);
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
}

// Fingertip paths in the plane coordinates of the current T (x, y) and the distal segments'
// first two tablet_from_segment rows: the fit's 2-D map is then a correction of the current
// in-plane pose.
FingertipPaths FingertipPathsInTablet(const SessionWork& w) {
  const SyncResult& r = w.result;
  const Kin& kin = w.kin;
  const int n = w.num_frames;
  FingertipPaths paths;
  paths.rate_hz = w.recording.rate_hz;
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
  return paths;
}

// The trajectory and event clocks are independent measurements: a trajectory clock that
// differs from the event clock mid-log by more than the agreement limit is rejected.
void RejectTrajectoryClockFarFromEvents(const SessionWork& w, const std::vector<TrajectorySample>& samples,
                                        TrajectoryFit* fit) {
  const SyncResult& r = w.result;
  double lo = samples.front().touch_time_s, hi = lo;
  for (const auto& smp : samples) lo = std::min(lo, smp.touch_time_s), hi = std::max(hi, smp.touch_time_s);
  const double mid = (lo + hi) / 2;
  const double gap = (fit->offset_s + fit->drift_ppm * 1e-6 * mid) - (r.events.offset_s + r.events.drift_ppm * 1e-6 * mid);
  const double se = std::hypot(fit->offset_se_s, r.events.offset_se_s);
  if (std::abs(gap) > w.options.trajectory_agreement_se * se) {
    fit->ok = false;
    fit->reason = fmt::format("disagrees with the event clock by {:+.2f} ms mid-log ({:.1f} combined standard errors)",
                              gap * 1e3, std::abs(gap) / se);
  }
}

// The trajectory fit becomes the clock (and corrects the estimated in-plane tablet pose).
void ApplyTrajectoryFit(SessionWork& w, const TrajectoryFit& fit, bool drift_fitted) {
  SyncResult& r = w.result;
  r.trajectory = fit;
  r.clock.offset_s = fit.offset_s;
  r.clock.drift_ppm = fit.drift_ppm;
  if (drift_fitted) {
    r.clock.line_drift_ppm = fit.drift_ppm;
    r.clock.drift_se_ppm = fit.drift_se_ppm;
  }
  r.clock_source = "trajectory";
  if (w.estimate_inplane) {
    // mocap_from_tablet_new = mocap_from_tablet * [R(rotation), translation] in the plane.
    const Eigen::Matrix3d rz = RotationZyx(fit.rotation_rad, 0.0, 0.0);
    r.tablet.mocap_from_tablet_t_cm += r.tablet.mocap_from_tablet_r * Eigen::Vector3d(fit.translation_cm.x(), fit.translation_cm.y(), 0.0);
    r.tablet.mocap_from_tablet_r = r.tablet.mocap_from_tablet_r * rz;
  }
}

// §5: offset, drift and the 2-D map refined jointly from the paths of moving contacts, in
// rounds of labels and fit; the event (or count) clock stands when the fit fails.
void RefineWithTrajectories(SessionWork& w) {
  const SessionDescriptor& d = w.descriptor;
  const SyncOptions& o = w.options;
  SyncResult& r = w.result;
  r.clock_source = r.events.ok ? "events" : "counts";
  if (!o.refine_trajectories) return;
  const ContactLifetimes life = ContactLifetimesOf(w.touch);
  std::vector<int> previous_labels;
  for (int round = 0; round < o.trajectory_rounds; ++round) {
    std::vector<TrajectorySample> samples = LabelTrajectorySamples(w, life);
    std::vector<int> labels;
    for (const auto& smp : samples) labels.push_back(smp.finger);
    // Same labels as the last fit: refitting would return the same clock.
    if (round > 0 && labels == previous_labels) break;
    previous_labels = labels;
    const FingertipPaths paths = FingertipPathsInTablet(w);
    TrajectoryFitOptions trajectory_options = o.trajectory;
    trajectory_options.fit_drift = trajectory_options.fit_drift && d.sync.fit_drift;
    trajectory_options.drift_prior_ppm = o.events.drift_prior_ppm;
    TrajectoryFit fit = FitClockToTrajectories(paths, samples, r.clock.offset_s, r.clock.drift_ppm, 0.0,
                                               Eigen::Vector2d::Zero(), trajectory_options);
    if (fit.ok && r.events.ok && !samples.empty()) RejectTrajectoryClockFarFromEvents(w, samples, &fit);
    if (!fit.ok) {
      if (round == 0) {
        r.trajectory = fit;
        LogWarn("{}: no trajectory refinement ({}); the {} clock stands", w.context, fit.reason, r.clock_source);
      }
      break;
    }
    ApplyTrajectoryFit(w, fit, trajectory_options.fit_drift);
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

// The final clock at a touch time inside the data, where it is best determined.
void SetReferenceClock(SyncResult& r) {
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
}

// ---- §6 frames: pose in T, labels ----

// A touch contact of a written row with its frame's nearest-fingertip assignment.
struct TouchSample {
  int row, contact_id, frame_label;
  double x_in, y_in;
};

// The written rows and the per-frame labels of their contacts.
struct LabelledFrames {
  std::vector<int> touch_frame;        // per row, its touch frame
  std::vector<Eigen::VectorXd> pose;   // per row, the interpolated pose in T
  std::vector<TouchSample> samples;    // per contact of a row, in row order
  std::vector<std::vector<double>> tip_distance_cm;  // per sample, to each finger
  std::vector<std::vector<double>> tip_height_cm;    // per sample, each finger's
  std::map<int, std::array<int, kNumFingers>> votes;  // contact id -> per-frame assignments per finger
  std::map<int, int> majority;  // contact id -> the finger most of its frames assign
  int stable = 0;               // contacts assigned one finger in every frame
};

// Mocap poses with the root in T (rows of frames without a pose unset).
Eigen::MatrixXd PosesInTablet(const SessionWork& w) {
  Eigen::MatrixXd poses(w.num_frames, w.model.num_dofs());
  for (int i = 0; i < w.num_frames; ++i)
    if (w.kin.valid[static_cast<std::size_t>(i)]) poses.row(i) = RootToTablet(w.result.tablet, w.kin.q.row(i).transpose()).transpose();
  return poses;
}

// The minimum-total-distance assignment of a row's contacts (at most five) to the
// fingertips of its pose q (T).
void AssignContactsOfRow(SessionWork& w, int row, const io::TouchFrame& fr, const Eigen::VectorXd& q,
                         LabelledFrames* frames) {
  SyncResult& r = w.result;
  kinematics::HandModelData& data = w.model_data;
  kinematics::ForwardKinematics(w.model, q, &data);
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
    frames->samples.push_back({row, fr.contacts[j].contact_id, a[j], fr.contacts[j].x_in, fr.contacts[j].y_in});
    std::vector<double> dist(kNumFingers), h(kNumFingers);
    for (int f = 0; f < kNumFingers; ++f) {
      dist[static_cast<std::size_t>(f)] = cost(static_cast<Eigen::Index>(j), f);
      h[static_cast<std::size_t>(f)] = -data.fingertip_world(f, 2);
    }
    frames->tip_distance_cm.push_back(dist);
    frames->tip_height_cm.push_back(h);
  }
}

// A contact is one finger for its whole life: majority vote of the per-frame assignments.
void VoteContactFingers(LabelledFrames* frames) {
  for (const auto& s : frames->samples) {
    auto [it, inserted] = frames->votes.try_emplace(s.contact_id, std::array<int, kNumFingers>{});
    (void)inserted;
    ++it->second[static_cast<std::size_t>(s.frame_label)];
  }
  for (const auto& [id, v] : frames->votes) {
    frames->majority[id] = static_cast<int>(std::max_element(v.begin(), v.end()) - v.begin());
    frames->stable += std::count_if(v.begin(), v.end(), [](int c) { return c > 0; }) == 1;
  }
}

// §6: one row per touch frame inside the mocap (next to frames with a pose, inside the
// trials) with its pose interpolated in T, and the labels of its contacts.
LabelledFrames LabelFrames(SessionWork& w) {
  const SessionDescriptor& d = w.descriptor;
  SyncResult& r = w.result;
  const kinematics::HandModel& model = w.model;
  const int n = w.num_frames;
  const int num_dofs = model.num_dofs();
  const Eigen::MatrixXd tablet_poses = PosesInTablet(w);
  LabelledFrames frames;
  for (std::size_t k = 0; k < w.touch.frames.size(); ++k) {
    const auto& fr = w.touch.frames[k];
    const double x = w.MocapTime(fr.time_s) * w.recording.rate_hz;
    if (x < 0 || x > n - 1) {
      ++r.frames_outside;
      continue;
    }
    const int i0 = std::min(static_cast<int>(std::floor(x)), n - 1), i1 = std::min(i0 + 1, n - 1);
    if (!w.kin.valid[static_cast<std::size_t>(i0)] || !w.kin.valid[static_cast<std::size_t>(i1)]) {
      ++r.frames_dropped_invalid;
      continue;
    }
    if (!d.trials.empty() && !TrialAt(d.trials, w.MocapTime(fr.time_s))) {
      ++r.frames_outside_trials;
      continue;
    }
    const double weight = x - i0;
    Eigen::VectorXd q = tablet_poses.row(i0).transpose();
    for (int j = 0; j < num_dofs; ++j) {
      const double a = tablet_poses(i0, j), b = tablet_poses(i1, j);
      q[j] = model.wrap_mask()[static_cast<std::size_t>(j)] ? WrapAngleRad(a + weight * WrapAngleRad(b - a))
                                                            : a + weight * (b - a);
    }
    const int row = static_cast<int>(frames.touch_frame.size());
    frames.touch_frame.push_back(static_cast<int>(k));
    frames.pose.push_back(q);
    if (fr.contacts.empty()) continue;
    AssignContactsOfRow(w, row, fr, q, &frames);
  }
  VoteContactFingers(&frames);
  return frames;
}

// ---- §6-7 the result's rows, trials and label statistics ----

// Per row: the times, the pose and the wrist; the trials (the descriptor's, else from gaps).
void WriteRowsAndTrials(SessionWork& w, const LabelledFrames& frames) {
  const SessionDescriptor& d = w.descriptor;
  SyncResult& r = w.result;
  const int rows = static_cast<int>(frames.touch_frame.size());
  const int num_dofs = w.model.num_dofs();
  r.touch_in.setConstant(rows, 10, -1.0);
  r.contact.setZero(rows, kNumFingers);
  r.contact_id.setConstant(rows, kNumFingers, -1);
  r.pose.resize(rows, num_dofs);
  r.wrist_cm.resize(rows, 3);
  std::vector<int> row_contacts;
  for (int i = 0; i < rows; ++i) {
    const auto& fr = w.touch.frames[static_cast<std::size_t>(frames.touch_frame[static_cast<std::size_t>(i)])];
    r.touch_time_s.push_back(fr.time_s);
    r.time_s.push_back(w.MocapTime(fr.time_s));
    row_contacts.push_back(static_cast<int>(fr.contacts.size()));
    r.pose.row(i) = frames.pose[static_cast<std::size_t>(i)].transpose();
    r.wrist_cm.row(i) = frames.pose[static_cast<std::size_t>(i)].head<3>().transpose();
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
}

// Each contact's final finger (its majority, the per-frame one in rows where two contacts
// vote for one finger) into touch_in, contact and contact_id, and the label statistics.
void WriteLabels(SessionWork& w, LabelledFrames& frames) {
  SyncResult& r = w.result;
  const std::vector<TouchSample>& samples = frames.samples;
  double dist_sum = 0;
  int agree = 0, in_contact = 0;
  for (std::size_t b = 0; b < samples.size();) {
    std::size_t e = b;
    while (e < samples.size() && samples[e].row == samples[b].row) ++e;
    std::array<int, kNumFingers> used{};
    bool conflict = false;
    for (std::size_t s = b; s < e; ++s) conflict = conflict || used[static_cast<std::size_t>(frames.majority[samples[s].contact_id])]++ > 0;
    if (conflict) ++r.labels.conflicts;
    for (std::size_t s = b; s < e; ++s) {
      const int f = conflict ? samples[s].frame_label : frames.majority[samples[s].contact_id];
      const int row = samples[s].row;
      r.touch_in(row, 2 * f) = samples[s].x_in;
      r.touch_in(row, 2 * f + 1) = samples[s].y_in;
      r.contact(row, f) = 1;
      r.contact_id(row, f) = samples[s].contact_id;
      agree += f == samples[s].frame_label;
      dist_sum += frames.tip_distance_cm[s][static_cast<std::size_t>(f)];
      in_contact += frames.tip_height_cm[s][static_cast<std::size_t>(f)] < w.contact_height_cm;
    }
    b = e;
  }
  const double ns = std::max<double>(1.0, static_cast<double>(samples.size()));
  r.labels.samples = static_cast<int>(samples.size());
  r.labels.contacts = static_cast<int>(frames.votes.size());
  r.labels.agreement = agree / ns;
  r.labels.stable_contacts =
      frames.votes.empty() ? 0.0 : static_cast<double>(frames.stable) / static_cast<double>(frames.votes.size());
  r.labels.mean_distance_mm = kMmPerCm * dist_sum / ns;
  r.labels.in_contact_fraction = in_contact / ns;
}

// §6-7: the result's rows, trials, labels and DOF names; refuses a session without a row.
void WriteFrames(SessionWork& w, LabelledFrames& frames) {
  SyncResult& r = w.result;
  const int num_dofs = w.model.num_dofs();
  WriteRowsAndTrials(w, frames);
  WriteLabels(w, frames);
  r.dof_names = w.model.dof_names();
  for (int j = 0; j < num_dofs; ++j) r.dof_units.push_back(w.model.angular_mask()[static_cast<std::size_t>(j)] ? "rad" : "cm");
  if (frames.touch_frame.empty())
    throw InputError::At(w.context, "synchronised frames", "touch frames inside the motion capture with a valid pose",
                         fmt::format("none ({} outside, {} next to invalid mocap frames)", r.frames_outside,
                                     r.frames_dropped_invalid));
}

}  // namespace

SyncResult SynchronizeSession(const SessionDescriptor& d, const SyncOptions& o) {
  SessionWork w(d, o);
  const std::vector<Eigen::Vector3d> all_tips = FitPosesInMocap(w);  // §1
  FitTabletPlane(w, all_tips);                                       // §2
  SearchClock(w);                                                    // §3-4
  if (w.estimate_inplane) FitInPlanePose(w);                         // §4a
  RefineWithTrajectories(w);                                         // §5
  SetReferenceClock(w.result);
  LabelledFrames frames = LabelFrames(w);                            // §6
  WriteFrames(w, frames);                                            // §6-7
  return std::move(w.result);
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
  for (double v : {r.clock.offset_s, r.clock.drift_ppm, r.clock.mismatch_minimum, r.clock.global.margin, r.labels.agreement})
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
  h5.WriteScalar("sync/mismatch_min", r.clock.mismatch_minimum, "1");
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
