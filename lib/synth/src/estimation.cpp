#include "handpose/synth/estimation.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <map>
#include <system_error>

#include <fmt/format.h>

#include "estimation_plan.hpp"
#include "estimation_solve.hpp"
#include "handpose/core/config_dir.hpp"
#include "handpose/core/atomic_file.hpp"
#include "handpose/core/error.hpp"
#include "handpose/core/logging.hpp"
#include "handpose/core/units.hpp"
#include "handpose/mocap/c3d.hpp"
#include "handpose/io/h5_file.hpp"
#include "handpose/touch/touch_log.hpp"
#include "handpose/touch/tuio.hpp"
#include "handpose/mocap/vicon_csv.hpp"


namespace handpose::synth {

using kinematics::kNumFingers;
using namespace detail;  // NOLINT: the internal pieces of this module

namespace {

constexpr unsigned T = 1u, I = 2u, M = 4u, R = 8u, L = 16u;

// Sensor figures (docs/synth-estimation.md gives the sources).
constexpr double kMarkerNoiseMm = 0.4;        // per axis
constexpr double kTouchNoiseMm = 1.0;         // per axis
constexpr double kModelOutputAngleSdDeg = 0.5;
constexpr double kModelOutputPositionSdMm = 0.5;
constexpr double kModelOutputTauS = 0.2;
constexpr double kNearSurfaceCm = 2.0;

std::string ProvenanceLine(const Provenance& p) {
  return fmt::format("{} {} (commit {}), seed {}", p.tool.empty() ? "handpose-synth" : p.tool, p.tool_version,
                     p.git_commit, p.seed);
}

// Occlusion gaps: a marker drops out at a rate per second (higher for fingertip
// markers close to the surface, where cameras see them at grazing angles) for a
// log-normal number of frames (median 6 = 50 ms).
double GapRatePerS(const std::string& name, double height_cm) {
  const bool tip = name.size() > 4 && name.compare(name.size() - 4, 4, "_tip") == 0;
  const bool thumb = name.rfind("thumb", 0) == 0;
  const bool palm = name.rfind("wrist", 0) == 0 || name == "hand_back" || name.find("knuckle") != std::string::npos;
  double rate = palm ? 0.02 : thumb ? 0.08 : 0.05;
  if (tip && height_cm < kNearSurfaceCm) rate += 1.0;
  return rate;
}

struct TouchBuild {
  io::TouchLog log;
  Eigen::MatrixXd true_xy_in;  // per sample: x, y
  std::vector<int> sample_frame, sample_contact_id, sample_finger, sample_interval;
  std::vector<double> sample_x_in, sample_y_in;
  std::vector<int> contact_finger, contact_interval;
  std::vector<double> contact_begin_s, contact_end_s;
};

TouchBuild BuildTouch(const SessionPlan& plan, const SolvedSession& solved, const kinematics::HandModel& model, Rng* rng) {
  TouchBuild b;
  b.log.device = io::DeviceGeometry::IPad2();
  b.log.epoch_unix_s = plan.epoch_unix_s;
  kinematics::HandModelData data(model);
  const double width_in = b.log.device.width_in, height_in = b.log.device.height_in;
  std::map<int, int> id_of_interval;
  std::map<int, io::TouchContact> alive;  // contact id -> last position
  std::vector<std::array<double, 2>> true_xy;
  const int frames = static_cast<int>(solved.touch_time_s.size());
  for (int k = 0; k < frames; ++k) {
    const double t = solved.touch_time_s[k];
    io::TouchFrame frame;
    frame.time_s = t;
    bool fk_done = false;
    std::map<int, io::TouchContact> now;
    for (int f = 0; f < kNumFingers; ++f) {
      const int interval = solved.touch_interval(k, f);
      if (interval < 0) continue;
      if (!fk_done) {
        kinematics::ForwardKinematics(model, solved.touch_q.row(k).transpose(), &data);
        fk_done = true;
      }
      auto [it, inserted] = id_of_interval.try_emplace(interval, static_cast<int>(b.contact_finger.size()));
      const int id = it->second;
      if (inserted) {
        b.contact_finger.push_back(f);
        b.contact_interval.push_back(interval);
        b.contact_begin_s.push_back(t);
        b.contact_end_s.push_back(t);
      }
      b.contact_end_s[static_cast<std::size_t>(id)] = t;
      const double tx = data.fingertip_world(f, 0) / kCmPerInch, ty = data.fingertip_world(f, 1) / kCmPerInch;
      const double x = std::clamp(tx + rng->Normal(0.0, kTouchNoiseMm / kMmPerInch), 0.0, width_in);
      const double y = std::clamp(ty + rng->Normal(0.0, kTouchNoiseMm / kMmPerInch), 0.0, height_in);
      frame.contacts.push_back({id, x, y});
      now[id] = {id, x, y};
      b.sample_frame.push_back(k);
      b.sample_contact_id.push_back(id);
      b.sample_finger.push_back(f);
      b.sample_interval.push_back(interval);
      b.sample_x_in.push_back(x);
      b.sample_y_in.push_back(y);
      true_xy.push_back({tx, ty});
    }
    std::sort(frame.contacts.begin(), frame.contacts.end(),
              [](const io::TouchContact& a, const io::TouchContact& c) { return a.contact_id < c.contact_id; });
    for (const auto& [id, c] : alive) {
      if (!now.count(id)) b.log.events.push_back({t, id, c.x_in, c.y_in, io::TouchPhase::kEnd});
    }
    for (const auto& c : frame.contacts) {
      b.log.events.push_back({t, c.contact_id, c.x_in, c.y_in, alive.count(c.contact_id) ? io::TouchPhase::kMove : io::TouchPhase::kBegin});
    }
    alive = std::move(now);
    b.log.frames.push_back(std::move(frame));
  }
  const double t_end = frames > 0 ? solved.touch_time_s[frames - 1] + 1.0 / kTouchRateHz : 0.0;
  for (const auto& [id, c] : alive) b.log.events.push_back({t_end, id, c.x_in, c.y_in, io::TouchPhase::kEnd});
  b.true_xy_in.resize(static_cast<Eigen::Index>(true_xy.size()), 2);
  for (std::size_t i = 0; i < true_xy.size(); ++i) {
    b.true_xy_in(static_cast<Eigen::Index>(i), 0) = true_xy[i][0];
    b.true_xy_in(static_cast<Eigen::Index>(i), 1) = true_xy[i][1];
  }
  return b;
}

// Root DOFs (tx, ty, tz cm; rz, ry, rx rad) of a tablet-frame pose expressed in the mocap frame.
Eigen::Matrix<double, 6, 1> RootInMocap(const SessionPlan& plan, const Eigen::VectorXd& q_tablet) {
  const Eigen::Matrix3d r = plan.mocap_from_tablet_r * RotationZyx(q_tablet[3], q_tablet[4], q_tablet[5]);
  Eigen::Matrix<double, 6, 1> out;
  out.head<3>() = plan.mocap_from_tablet_r * q_tablet.head<3>() + plan.mocap_from_tablet_t_mm / kMmPerCm;
  out.tail<3>() = ZyxFromRotation(r);
  return out;
}

io::MocapRecording BuildMocap(const SessionPlan& plan, const SolvedSession& solved, const kinematics::HandModel& model,
                              Rng* rng, Eigen::MatrixXd* markers_true_mm) {
  const int frames = static_cast<int>(solved.mocap_time_s.size());
  const int nm = model.num_markers();
  std::vector<std::string> labels;
  for (const auto& m : model.markers()) labels.push_back(m.name);
  io::MocapRecording rec = io::MakeEmptyRecording(frames, labels, kMocapRateHz);
  rec.metadata.subject = "S1";
  markers_true_mm->resize(frames, 3 * nm);
  kinematics::HandModelData data(model);
  std::vector<int> gap_left(static_cast<std::size_t>(nm), 0);
  for (int i = 0; i < frames; ++i) {
    kinematics::ForwardKinematics(model, solved.mocap_q.row(i).transpose(), &data);
    for (int m = 0; m < nm; ++m) {
      const kinematics::Site& site = model.markers()[static_cast<std::size_t>(m)];
      const Eigen::Isometry3d& frame = data.joint_world[static_cast<std::size_t>(site.joint)];
      const Eigen::Vector3d p_t = frame * (site.offset_cm + plan.marker_offset_cm[static_cast<std::size_t>(m)]);
      const Eigen::Vector3d p_m = plan.mocap_from_tablet_r * (p_t * kMmPerCm) + plan.mocap_from_tablet_t_mm;
      markers_true_mm->block<1, 3>(i, 3 * m) = p_m.transpose();
      int& left = gap_left[static_cast<std::size_t>(m)];
      if (left == 0 && rng->Bernoulli(GapRatePerS(site.name, -p_t.z()) / kMocapRateHz)) {
        left = std::clamp(static_cast<int>(std::lround(6.0 * std::exp(0.8 * rng->Normal()))), 1, 120);
      }
      const Eigen::Vector3d noise(rng->Normal(0.0, kMarkerNoiseMm), rng->Normal(0.0, kMarkerNoiseMm),
                                  rng->Normal(0.0, kMarkerNoiseMm));
      const double residual = 0.3 + 0.3 * std::abs(rng->Normal());
      if (left > 0) {
        --left;
        continue;  // stays NaN / invisible
      }
      rec.positions_mm[static_cast<std::size_t>(i)].col(m) = p_m + noise;
      rec.visible(i, m) = true;
      rec.residual_mm(i, m) = residual;
    }
  }

  // Model outputs: the subject calibration's joint angles, off the truth by a slowly
  // varying tracking error as a skeleton solver's would be.
  const double rho = std::exp(-1.0 / (kMocapRateHz * kModelOutputTauS));
  const double innovation = std::sqrt(1.0 - rho * rho);
  auto ar1 = [&](int rows, double sd) {
    Eigen::MatrixXd e(rows, 3);
    Eigen::RowVector3d x(rng->Normal(0, sd), rng->Normal(0, sd), rng->Normal(0, sd));
    for (int i = 0; i < rows; ++i) {
      e.row(i) = x;
      x = rho * x + innovation * Eigen::RowVector3d(rng->Normal(0, sd), rng->Normal(0, sd), rng->Normal(0, sd));
    }
    return e;
  };
  io::MocapChannel pos{"root_position", {"X", "Y", "Z"}, {"mm", "mm", "mm"}, Eigen::MatrixXd(frames, 3)};
  io::MocapChannel ang{"root_angles", {"X", "Y", "Z"}, {"deg", "deg", "deg"}, Eigen::MatrixXd(frames, 3)};
  const Eigen::MatrixXd pos_err = ar1(frames, kModelOutputPositionSdMm);
  const Eigen::MatrixXd ang_err = ar1(frames, kModelOutputAngleSdDeg);
  for (int i = 0; i < frames; ++i) {
    const Eigen::Matrix<double, 6, 1> root = RootInMocap(plan, solved.mocap_q.row(i).transpose());
    pos.values.row(i) = (root.head<3>() * kMmPerCm).transpose() + pos_err.row(i);
    for (int c = 0; c < 3; ++c) ang.values(i, c) = WrapAngleRad(root[3 + c] + ang_err(i, c) * kRadPerDeg) * kDegPerRad;
  }
  rec.model_outputs.push_back(std::move(pos));
  rec.model_outputs.push_back(std::move(ang));
  for (const kinematics::Joint& joint : model.joints()) {
    if (joint.parent < 0 || joint.num_dofs == 0) continue;
    io::MocapChannel ch{joint.name + "_angles", {"X", "Y", "Z"}, {"deg", "deg", "deg"}, Eigen::MatrixXd::Zero(frames, 3)};
    const Eigen::MatrixXd err = ar1(frames, kModelOutputAngleSdDeg);
    for (int d = 0; d < std::min(3, joint.num_dofs); ++d) {
      ch.values.col(d) = solved.mocap_q.col(joint.first_dof + d) * kDegPerRad + err.col(d);
    }
    rec.model_outputs.push_back(std::move(ch));
  }
  rec.CheckInvariants("handpose-synth mocap");
  return rec;
}

template <typename Derived>
Eigen::Matrix<std::int8_t, Eigen::Dynamic, Eigen::Dynamic> ToInt8(const Eigen::MatrixBase<Derived>& m) {
  return m.template cast<std::int8_t>();
}

std::string SessionToml(const SessionPlan& plan, const std::string& mocap_file, const std::string& touch_file,
                        TouchFormat touch_format, const std::string& hand_model, const Provenance& provenance) {
  std::string s;
  s += fmt::format("# Simulated session written by {}.\n", ProvenanceLine(provenance));
  s += "# Contract: docs/session-descriptor.md.\n";
  s += "format = \"handpose.session-descriptor\"\nformat_version = 1\n";
  s += fmt::format("name = \"{}\"\nsubject = \"S1\"\nhand = \"right\"\n\n", plan.name);
  s += fmt::format("[mocap]\nfile = \"{}\"\nhand_model = \"{}\"\nmarker_prefix = \"\"\npose_source = \"auto\"\n\n", mocap_file,
                   hand_model);
  s += fmt::format("[touch]\nfile = \"{}\"\n", touch_file);
  if (touch_format == TouchFormat::kCsv) s += "units = \"in\"\n";
  s += "\n[device]\nmodel = \"iPad 2\"\nwidth_px = 1024\nheight_px = 768\nppi = 132\norientation = \"landscape\"\n";
  return s;
}

SessionSummary SimulateOne(const std::string& name, const EstimationOptions& options, const kinematics::HandModel& model,
                           const SynergyModel& syn, const std::filesystem::path& out_dir, const Provenance& provenance) {
  const SessionPlan plan = PlanSession(name, options, model, syn);
  LogInfo("{}: {} episodes, clock offset {:+.3f} s, drift {:+.1f} ppm", name, plan.episodes.size(), plan.offset_s,
          plan.drift_ppm);
  const SolvedSession solved = SolveSession(plan, model, syn, options.seed, options.threads);
  Rng sensor_rng = Rng::Derive(options.seed, plan.sensor_stream);
  Eigen::MatrixXd markers_true_mm;
  const io::MocapRecording rec = BuildMocap(plan, solved, model, &sensor_rng, &markers_true_mm);
  const TouchBuild touch = BuildTouch(plan, solved, model, &sensor_rng);

  SessionSummary summary;
  summary.name = name;
  summary.mocap_frames = rec.num_frames();
  summary.touch_frames = static_cast<int>(solved.touch_time_s.size());
  summary.offset_s = plan.offset_s;
  summary.drift_ppm = plan.drift_ppm;
  summary.duration_s = rec.num_frames() / kMocapRateHz;
  summary.solves = solved.solves;
  summary.max_contact_error_mm = solved.max_contact_error_cm * kMmPerCm;

  // ---- per-frame contact masks and protocol counts ----
  const int frames = summary.touch_frames;
  Eigen::VectorXi mask(frames);
  std::map<unsigned, int> per_combination;
  for (int k = 0; k < frames; ++k) {
    unsigned m = 0;
    for (int f = 0; f < kNumFingers; ++f)
      if (solved.touch_state(k, f) == kInContact) m |= 1u << f;
    mask[k] = static_cast<int>(m);
    if (m != 0) {
      ++summary.contact_frames;
      ++per_combination[m];
    }
    const int e = solved.touch_episode[k];
    const double t = solved.touch_mocap_time_s[k];
    if (plan.training) {
      const Episode& ep = plan.episodes[static_cast<std::size_t>(e)];
      if (m == ep.mask && t >= ep.hold_start_s && t < ep.hold_end_s) ++summary.protocol_frames;
    } else if (PopCount(m) >= 2 && IsTrainingCombination(m)) {
      ++summary.protocol_frames;
    }
  }

  // ---- the session folder ----
  const std::filesystem::path dir = out_dir / name;
  std::filesystem::create_directories(dir);
  std::string mocap_file;
  if (options.mocap_format != MocapFormat::kCsv) {
    io::C3dWriteOptions c3d;
    c3d.software_version = ProvenanceLine(provenance);
    io::WriteC3d(dir / "mocap.c3d", rec, c3d);
    summary.files.push_back(dir / "mocap.c3d");
    mocap_file = "mocap.c3d";
  }
  if (options.mocap_format != MocapFormat::kC3d) {
    io::WriteViconCsv(dir / "mocap.csv", rec);
    summary.files.push_back(dir / "mocap.csv");
    if (mocap_file.empty()) mocap_file = "mocap.csv";
  }
  std::string touch_file;
  if (options.touch_format == TouchFormat::kTuio) {
    io::TuioWriteOptions tuio;
    tuio.source = "handpose-synth";
    tuio.epoch_unix_s = plan.epoch_unix_s;
    io::WriteTuioLog(dir / "touch.osc", touch.log, tuio);
    touch_file = "touch.osc";
  } else {
    io::WriteTouchCsv(dir / "touch.csv", touch.log, io::TouchUnits::kInches);
    touch_file = "touch.csv";
  }
  summary.files.push_back(dir / touch_file);
  const std::string hand_name = options.hand_model_name.empty() ? options.hand_model.string() : options.hand_model_name;
  WriteFileAtomic(dir / "session.toml", SessionToml(plan, mocap_file, touch_file, options.touch_format, hand_name, provenance));
  summary.files.push_back(dir / "session.toml");

  // ---- ground truth ----
  const std::filesystem::path truth_path = out_dir / "truth" / (name + ".h5");
  std::filesystem::create_directories(truth_path.parent_path());
  io::H5Writer h5(truth_path, kTruthFormat, kTruthFormatVersion);
  h5.WriteProvenance(provenance);
  h5.SetAttr("/", "session", name);
  h5.SetAttr("/", "hand_model", hand_name);
  h5.WriteScalar("clock/offset_s", plan.offset_s, "s");
  h5.WriteScalar("clock/drift_ppm", plan.drift_ppm, "ppm");
  h5.WriteScalar("clock/touch_epoch_unix_s", plan.epoch_unix_s, "s");
  h5.WriteMatrix("tablet/mocap_from_tablet_rotation", plan.mocap_from_tablet_r);
  h5.WriteVector("tablet/mocap_from_tablet_translation_mm", plan.mocap_from_tablet_t_mm, "mm");
  h5.WriteVector("tablet/mocap_from_tablet_rotation_zyx_deg", ZyxFromRotation(plan.mocap_from_tablet_r) * kDegPerRad, "deg");
  h5.WriteScalar("tablet/width_in", touch.log.device.width_in, "in");
  h5.WriteScalar("tablet/height_in", touch.log.device.height_in, "in");
  h5.WriteStrings("model/dof_names", model.dof_names());
  std::vector<std::string> marker_names;
  for (const auto& m : model.markers()) marker_names.push_back(m.name);
  h5.WriteStrings("model/marker_names", marker_names);
  Eigen::MatrixXd marker_offset(model.num_markers(), 3);
  for (int m = 0; m < model.num_markers(); ++m) marker_offset.row(m) = plan.marker_offset_cm[static_cast<std::size_t>(m)].transpose();
  h5.WriteMatrix("model/marker_placement_offset_cm", marker_offset, "cm");

  h5.WriteVector("touch/time_s", solved.touch_time_s, "s");
  h5.WriteVector("touch/mocap_time_s", solved.touch_mocap_time_s, "s");
  h5.WriteMatrix("touch/pose", solved.touch_q);
  h5.SetAttr("touch/pose", "units", "rad (angles), cm (root translation); tablet frame");
  h5.WriteMatrix("touch/finger_state", ToInt8(solved.touch_state));
  h5.WriteVector("touch/contact_mask", mask);
  h5.WriteVector("touch/episode", solved.touch_episode);
  h5.WriteVector("touch/samples/frame", touch.sample_frame);
  h5.WriteVector("touch/samples/contact_id", touch.sample_contact_id);
  h5.WriteVector("touch/samples/finger", touch.sample_finger);
  h5.WriteVector("touch/samples/x_in", touch.sample_x_in, "in");
  h5.WriteVector("touch/samples/y_in", touch.sample_y_in, "in");
  h5.WriteMatrix("touch/samples/true_xy_in", touch.true_xy_in, "in");
  h5.WriteVector("touch/contacts/finger", touch.contact_finger);
  h5.WriteVector("touch/contacts/begin_s", touch.contact_begin_s, "s");
  h5.WriteVector("touch/contacts/end_s", touch.contact_end_s, "s");

  h5.WriteVector("mocap/time_s", solved.mocap_time_s, "s");
  h5.WriteMatrix("mocap/pose", solved.mocap_q);
  h5.SetAttr("mocap/pose", "units", "rad (angles), cm (root translation); tablet frame");
  h5.WriteMatrix("mocap/finger_state", ToInt8(solved.mocap_state));
  h5.WriteMatrix("mocap/markers_true_mm", markers_true_mm, "mm");
  h5.WriteScalar("mocap/marker_noise_sd_mm", kMarkerNoiseMm, "mm");
  h5.WriteScalar("touch/noise_sd_mm", kTouchNoiseMm, "mm");

  std::vector<std::string> kinds;
  std::vector<int> ep_mask;
  std::vector<double> hold_start, hold_end, approach_start, leave_end;
  for (const Episode& ep : plan.episodes) {
    kinds.push_back(ep.kind);
    ep_mask.push_back(static_cast<int>(ep.mask));
    approach_start.push_back(ep.approach_start_s);
    hold_start.push_back(ep.hold_start_s);
    hold_end.push_back(ep.hold_end_s);
    leave_end.push_back(ep.leave_end_s);
  }
  h5.WriteStrings("episodes/kind", kinds);
  h5.WriteVector("episodes/mask", ep_mask);
  h5.WriteVector("episodes/approach_start_s", approach_start, "s");
  h5.WriteVector("episodes/hold_start_s", hold_start, "s");
  h5.WriteVector("episodes/hold_end_s", hold_end, "s");
  h5.WriteVector("episodes/leave_end_s", leave_end, "s");

  std::vector<int> combo_mask, combo_frames;
  for (const auto& [m, count] : per_combination) {
    combo_mask.push_back(static_cast<int>(m));
    combo_frames.push_back(count);
  }
  h5.WriteVector("counts/combination_mask", combo_mask);
  h5.WriteVector("counts/combination_frames", combo_frames);
  h5.SetAttr("counts", "mocap_frames", summary.mocap_frames);
  h5.SetAttr("counts", "touch_frames", summary.touch_frames);
  h5.SetAttr("counts", "contact_frames", summary.contact_frames);
  h5.SetAttr("counts", "protocol_frames", summary.protocol_frames);
  h5.SetAttr("counts", "protocol_frames_meaning",
             plan.training ? "touch frames with the trial's full finger combination during its hold"
                           : "touch frames with >= 2 contacts in a training combination (what the thesis kept)");
  h5.Commit();
  summary.files.push_back(truth_path);
  return summary;
}

}  // namespace

MocapFormat ParseMocapFormat(const std::string& name) {
  if (name == "c3d") return MocapFormat::kC3d;
  if (name == "csv") return MocapFormat::kCsv;
  if (name == "both") return MocapFormat::kBoth;
  throw UsageError("--mocap-format: expected c3d, csv or both, got '" + name + "'");
}

TouchFormat ParseTouchFormat(const std::string& name) {
  if (name == "tuio") return TouchFormat::kTuio;
  if (name == "csv") return TouchFormat::kCsv;
  throw UsageError("--touch-format: expected tuio or csv, got '" + name + "'");
}

const std::array<unsigned, 10>& TrainingCombinations() {
  // Five; the four fingers with and without the thumb; the tripod, three fingers
  // and thumb-middle-ring; the pinch, thumb-middle, thumb-little and index-middle.
  static const std::array<unsigned, 10> kCombos = {T | I | M | R | L, T | I | M | R, I | M | R | L, T | I | M,
                                                    I | M | R, T | M | R, T | I, T | M, T | L, I | M};
  return kCombos;
}

std::filesystem::path DefaultHandModelPath() {
  return ShippedConfigDir() / "hand" / "default-48dof.toml";
}

EstimationResult SimulateEstimation(const EstimationOptions& options_in, const std::filesystem::path& out_dir,
                                    const Provenance& provenance) {
  const auto start = std::chrono::steady_clock::now();
  EstimationOptions options = options_in;
  if (!(options.scale > 0.0 && options.scale <= 4.0))
    throw UsageError(fmt::format("--scale: expected a fraction in (0, 4], got {}", options.scale));
  if (options.offset_s && !(std::isfinite(*options.offset_s) && std::abs(*options.offset_s) <= 1000.0))
    throw UsageError(fmt::format("--offset: expected seconds in [-1000, 1000], got {}", *options.offset_s));
  if (options.sessions.empty()) throw UsageError("no session to simulate (expected train and/or test)");
  if (options.hand_model.empty()) {
    options.hand_model = DefaultHandModelPath();
    if (options.hand_model_name.empty()) options.hand_model_name = "default-48dof";
  }
  const kinematics::HandModel model = kinematics::HandModel::FromToml(options.hand_model);
  if (model.joints().empty() || model.joints()[0].type != kinematics::JointType::kFree ||
      model.joints()[0].first_dof != 0)
    throw ConfigError(options.hand_model.string() + ": the simulator needs a free root joint first (tx ty tz rz ry rx)");
  const SynergyModel syn = SynergyModel::ForHand(model);

  std::error_code ec;
  std::filesystem::create_directories(out_dir, ec);
  if (ec || !std::filesystem::is_directory(out_dir))
    throw IoError(fmt::format("{}: cannot create the output folder: {}", out_dir.string(), ec ? ec.message() : "not a folder"));

  EstimationResult result;
  for (const std::string& name : options.sessions) {
    result.sessions.push_back(SimulateOne(name, options, model, syn, out_dir, provenance));
    const SessionSummary& s = result.sessions.back();
    LogInfo("{}: {} mocap frames, {} touch frames ({} with contact, {} protocol), {} solves, max contact error {:.4f} mm",
            name, s.mocap_frames, s.touch_frames, s.contact_frames, s.protocol_frames, s.solves, s.max_contact_error_mm);
  }
  result.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return result;
}

}  // namespace handpose::synth
