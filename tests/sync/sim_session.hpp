// Test-only generator of estimation sessions in the descriptor format (the real
// simulator is handpose-synth's): tap-and-slide episodes of random finger sets on a
// tablet at a random pose in the mocap frame; the touching fingertips are placed on
// the screen by 1-D Newton on each finger's MCP flexion. Mocap at 120 Hz (model
// outputs with noise and/or the model's markers), touch log at 60 Hz on its own clock
// t_mocap = offset + (1 + drift) t_touch. Truth stays in memory; nothing of it is
// written into the session folder.
#pragma once

#include <array>
#include <cmath>
#include <filesystem>
#include <map>
#include <numbers>
#include <string>
#include <vector>

#include <Eigen/Geometry>
#include <fmt/format.h>

#include "handpose/core/atomic_file.hpp"
#include "handpose/core/rng.hpp"
#include "handpose/core/units.hpp"
#include "handpose/mocap/c3d.hpp"
#include "handpose/mocap/mocap.hpp"
#include "handpose/touch/touch_log.hpp"
#include "handpose/touch/tuio.hpp"
#include "handpose/kinematics/forward_kinematics.hpp"
#include "handpose/sync/tablet.hpp"
#include "testing/testing.hpp"

namespace handpose::sync::test {

namespace kin = handpose::kinematics;

struct SimOptions {
  std::uint64_t seed = 1;
  double mocap_s = 90.0;
  double offset_s = 3.0;
  double drift_ppm = 0.0;
  bool model_outputs = true;
  bool markers = true;
  bool tuio = true;          // else the CSV touch log in inches
  double angle_noise_deg = 0.2;
  double position_noise_mm = 0.3;
  double marker_noise_mm = 0.4;
  bool periodic = false;     // identical taps at a fixed period (ambiguous offset)
  std::string sync_toml;     // extra [sync] lines
};

struct SimTruth {
  double offset_s = 0, drift_ppm = 0;
  sync::TabletPose tablet;
  std::vector<double> touch_time_s;              // every touch frame (touch clock)
  std::vector<std::map<int, int>> finger_of;     // per touch frame: contact id -> finger
  std::vector<Eigen::VectorXd> touch_pose;       // per touch frame: pose in T
  std::vector<Eigen::VectorXd> mocap_pose_m;     // per mocap frame: pose in M (true)
  std::vector<Eigen::Vector3d> marker_offset_cm; // placement offsets added to the model's sites
  int touch_samples = 0;
};

inline const kin::HandModel& Model() {
  static const kin::HandModel m =
      kin::HandModel::FromToml(handpose::testing::SourceDir() / "configs/hand/default-48dof.toml");
  return m;
}

struct Episode {
  double t0 = 0, hold0 = 0, hold1 = 0, t1 = 0;  // approach start, hold, leave end (mocap clock)
  unsigned mask = 0;
  Eigen::VectorXd q;  // pose in T at the hold start (touching fingertips on the screen)
  Eigen::Vector2d slide_cm_per_s = Eigen::Vector2d::Zero();
  std::array<int, 5> id{};
};

inline double Smooth(double u) {
  u = std::clamp(u, 0.0, 1.0);
  return u * u * (3 - 2 * u);
}

class Simulator {
 public:
  explicit Simulator(const SimOptions& o) : o_(o), rng_(o.seed), data_(Model()) { Plan(); }

  // Pose in T at mocap time t, and the touching fingers.
  Eigen::VectorXd PoseAt(double t, unsigned* touching) const {
    *touching = 0;
    const Episode* e = nullptr;
    for (const auto& ep : eps_)
      if (t >= ep.t0 - 1.0 && t < ep.t1 + 1.0) {
        e = &ep;
        if (t >= ep.t0 && t < ep.t1) break;
      }
    if (e == nullptr) e = &eps_.front();
    Eigen::VectorXd q = e->q;
    double lift_cm = 3.0;
    if (t >= e->t0 && t < e->hold0) lift_cm = 3.0 * (1 - Smooth((t - e->t0) / (e->hold0 - e->t0)));
    else if (t >= e->hold0 && t < e->hold1) lift_cm = 0.0;
    else if (t >= e->hold1 && t < e->t1) lift_cm = 3.0 * Smooth((t - e->hold1) / (e->t1 - e->hold1));
    const double slide_t = std::clamp(t, e->hold0, e->hold1) - e->hold0;
    q.head<2>() += e->slide_cm_per_s * slide_t;
    q[2] -= lift_cm;  // height above the screen is -z
    if (lift_cm < 0.05) *touching = e->mask;
    return q;
  }

  SimTruth Write(const std::filesystem::path& dir) {
    namespace fs = std::filesystem;
    fs::create_directories(dir);
    const kin::HandModel& m = Model();
    SimTruth truth;
    truth.offset_s = o_.offset_s;
    truth.drift_ppm = o_.drift_ppm;
    truth.tablet = tablet_;
    const double rate = 120.0;
    const int frames = static_cast<int>(o_.mocap_s * rate);
    std::vector<std::string> labels;
    for (const auto& s : m.markers()) labels.push_back(s.name);
    io::MocapRecording rec = io::MakeEmptyRecording(frames, o_.markers ? labels : std::vector<std::string>{}, rate);
    if (!o_.markers) rec = io::MakeEmptyRecording(frames, {}, rate);
    for (int k = 0; k < m.num_markers(); ++k)
      truth.marker_offset_cm.emplace_back(rng_.Normal(0, 0.15), rng_.Normal(0, 0.15), rng_.Normal(0, 0.1));
    io::MocapChannel pos{"root_position", {"X", "Y", "Z"}, {"mm", "mm", "mm"}, Eigen::MatrixXd(frames, 3)};
    io::MocapChannel ang{"root_angles", {"X", "Y", "Z"}, {"deg", "deg", "deg"}, Eigen::MatrixXd(frames, 3)};
    std::vector<io::MocapChannel> joints;
    for (const auto& j : m.joints())
      if (j.parent >= 0 && j.num_dofs > 0)
        joints.push_back({j.name + "_angles", {"X", "Y", "Z"}, {"deg", "deg", "deg"}, Eigen::MatrixXd::Zero(frames, 3)});
    std::vector<int> gap(static_cast<std::size_t>(m.num_markers()), 0);
    for (int i = 0; i < frames; ++i) {
      unsigned touching = 0;
      const Eigen::VectorXd qt = PoseAt(i / rate, &touching);
      const Eigen::VectorXd qm = ToMocap(qt);
      truth.mocap_pose_m.push_back(qm);
      pos.values.row(i) = (qm.head<3>() * kMmPerCm).transpose() +
                          Eigen::RowVector3d(Noise(o_.position_noise_mm), Noise(o_.position_noise_mm), Noise(o_.position_noise_mm));
      for (int c = 0; c < 3; ++c) ang.values(i, c) = WrapAngleRad(qm[3 + c] + Noise(o_.angle_noise_deg) * kRadPerDeg) * kDegPerRad;
      std::size_t ch = 0;
      for (const auto& j : m.joints()) {
        if (j.parent < 0 || j.num_dofs == 0) continue;
        for (int d = 0; d < j.num_dofs; ++d)
          joints[ch].values(i, d) = qm[j.first_dof + d] * kDegPerRad + Noise(o_.angle_noise_deg);
        ++ch;
      }
      if (o_.markers) {
        kin::ForwardKinematics(m, qm, &data_);
        for (int k = 0; k < m.num_markers(); ++k) {
          int& g = gap[static_cast<std::size_t>(k)];
          if (g == 0 && rng_.Bernoulli(0.1 / rate)) g = rng_.UniformInt(2, 20);
          if (g > 0) {
            --g;
            continue;
          }
          const auto& s = m.markers()[static_cast<std::size_t>(k)];
          const Eigen::Vector3d p = data_.joint_world[static_cast<std::size_t>(s.joint)] * (s.offset_cm + truth.marker_offset_cm[static_cast<std::size_t>(k)]);
          rec.positions_mm[static_cast<std::size_t>(i)].col(k) =
              p * kMmPerCm + Eigen::Vector3d(Noise(o_.marker_noise_mm), Noise(o_.marker_noise_mm), Noise(o_.marker_noise_mm));
          rec.visible(i, k) = true;
          rec.residual_mm(i, k) = 0.5;
        }
      }
    }
    if (o_.model_outputs) {
      rec.model_outputs.push_back(pos);
      rec.model_outputs.push_back(ang);
      for (auto& j : joints) rec.model_outputs.push_back(std::move(j));
    }
    io::WriteC3d(dir / "mocap.c3d", rec);

    // Touch log on its own clock; its first frame in [0, 1) s (TUIO keeps whole seconds).
    io::TouchLog log;
    log.device = io::DeviceGeometry::IPad2();
    log.epoch_unix_s = 1700000000.0;
    const double scale = 1.0 + o_.drift_ppm * 1e-6;
    const double t_first = 0.2 + 0.5 * rng_.Uniform();
    const double touch_len = o_.mocap_s - 6.0 + rng_.Uniform(0, 3);
    std::map<int, int> alive_pos;
    for (int k = 0;; ++k) {
      const double tt = t_first + k / 60.0 + rng_.Uniform(-0.0005, 0.0005);
      if (tt > t_first + touch_len) break;
      const double tm = o_.offset_s + scale * tt;
      unsigned touching = 0;
      const Eigen::VectorXd q = PoseAt(tm, &touching);
      kin::ForwardKinematics(m, q, &data_);
      io::TouchFrame fr;
      fr.time_s = tt;
      std::map<int, int> fingers;
      const Episode* e = EpisodeAt(tm);
      for (int f = 0; f < 5; ++f) {
        if (!(touching >> f & 1u) || e == nullptr) continue;
        const double x = std::clamp(data_.fingertip_world(f, 0) / kCmPerInch + Noise(0.5) / kMmPerInch, 0.0, log.device.width_in);
        const double y = std::clamp(data_.fingertip_world(f, 1) / kCmPerInch + Noise(0.5) / kMmPerInch, 0.0, log.device.height_in);
        fr.contacts.push_back({e->id[static_cast<std::size_t>(f)], x, y});
        fingers[e->id[static_cast<std::size_t>(f)]] = f;
        ++truth.touch_samples;
      }
      std::sort(fr.contacts.begin(), fr.contacts.end(), [](const auto& a, const auto& b) { return a.contact_id < b.contact_id; });
      truth.touch_time_s.push_back(tt);
      truth.finger_of.push_back(fingers);
      truth.touch_pose.push_back(q);
      log.frames.push_back(fr);
    }
    for (std::size_t k = 0; k < log.frames.size(); ++k) {  // events for the CSV writer
      const auto& fr = log.frames[k];
      for (const auto& c : fr.contacts) {
        const bool was = k > 0 && std::any_of(log.frames[k - 1].contacts.begin(), log.frames[k - 1].contacts.end(),
                                              [&](const auto& p) { return p.contact_id == c.contact_id; });
        log.events.push_back({fr.time_s, c.contact_id, c.x_in, c.y_in, was ? io::TouchPhase::kMove : io::TouchPhase::kBegin});
      }
      if (k > 0)
        for (const auto& p : log.frames[k - 1].contacts)
          if (std::none_of(fr.contacts.begin(), fr.contacts.end(), [&](const auto& c) { return c.contact_id == p.contact_id; }))
            log.events.push_back({fr.time_s, p.contact_id, p.x_in, p.y_in, io::TouchPhase::kEnd});
    }
    std::string touch_file = o_.tuio ? "touch.osc" : "touch.csv";
    if (o_.tuio) {
      io::TuioWriteOptions w;
      w.full_update = true;
      io::WriteTuioLog(dir / touch_file, log, w);
    } else {
      io::WriteTouchCsv(dir / touch_file, log, io::TouchUnits::kInches);
    }
    std::string toml = fmt::format(
        "format = \"handpose.session-descriptor\"\nformat_version = 1\nname = \"sim{}\"\nsubject = \"S1\"\nhand = \"right\"\n\n"
        "[mocap]\nfile = \"mocap.c3d\"\nhand_model = \"default-48dof\"\npose_source = \"{}\"\n\n"
        "[touch]\nfile = \"{}\"\n{}\n[device]\nmodel = \"iPad 2\"\n\n[sync]\nmax_offset_s = 15.0\nmin_overlap_s = 10.0\n{}",
        o_.seed, o_.model_outputs ? "auto" : "markers", touch_file, o_.tuio ? "" : "units = \"in\"\n", o_.sync_toml);
    WriteFileAtomic(dir / "session.toml", toml);
    return truth;
  }

 private:
  double Noise(double sd) { return sd > 0 ? rng_.Normal(0, sd) : 0.0; }

  const Episode* EpisodeAt(double t) const {
    for (const auto& e : eps_)
      if (t >= e.t0 && t < e.t1) return &e;
    return nullptr;
  }

  Eigen::VectorXd ToMocap(const Eigen::VectorXd& qt) const {
    Eigen::VectorXd q = qt;
    q.head<3>() = tablet_.mocap_from_tablet_r * qt.head<3>() + tablet_.mocap_from_tablet_t_cm;
    q.segment<3>(3) = sync::ZyxFromRotation(tablet_.mocap_from_tablet_r * sync::RotationZyx(qt[3], qt[4], qt[5]));
    return q;
  }

  double TipZ(const Eigen::VectorXd& q, int f) {
    kin::ForwardKinematics(Model(), q, &data_);
    return data_.fingertip_world(f, 2);
  }

  // Flexes each finger at its MCP so touching tips lie on the screen (z = 0) and the
  // others 1.5-4 cm above it. False when a target is out of reach.
  bool PlaceFingers(Eigen::VectorXd* q, unsigned mask) {
    const double hover = -rng_.Uniform(1.5, 4.0);
    static const char* kMcp[5] = {"thumb_mcp_ry", "index_mcp_ry", "middle_mcp_ry", "ring_mcp_ry", "little_mcp_ry"};
    const kin::HandModel& m = Model();
    for (int f = 0; f < 5; ++f) {
      const int d = m.DofIndex(kMcp[f]);
      const double target = (mask >> f & 1u) ? 0.0 : hover;
      for (int it = 0; it < 30; ++it) {
        const double z = TipZ(*q, f) - target;
        if (std::abs(z) < 1e-5) break;
        Eigen::VectorXd q2 = *q;
        q2[d] += 1e-5;
        const double dz = (TipZ(q2, f) - target - z) / 1e-5;
        if (std::abs(dz) < 1e-6) return false;
        (*q)[d] = std::clamp((*q)[d] - std::clamp(z / dz, -0.3, 0.3), m.lower_limits()[d], m.upper_limits()[d]);
      }
      if (std::abs(TipZ(*q, f) - target) > 1e-3) return false;
    }
    return true;
  }

  void Plan() {
    const kin::HandModel& m = Model();
    // Tablet: tilted up to 15 deg, any yaw, somewhere in the capture volume.
    tablet_.mocap_from_tablet_r = sync::RotationZyx(rng_.Uniform(-3.1, 3.1), rng_.Uniform(-0.25, 0.25), std::numbers::pi + rng_.Uniform(-0.25, 0.25));
    tablet_.mocap_from_tablet_t_cm = Eigen::Vector3d(rng_.Uniform(-50, 50), rng_.Uniform(-50, 50), rng_.Uniform(60, 90));
    const double w_cm = 1024.0 / 132 * kCmPerInch, h_cm = 768.0 / 132 * kCmPerInch;
    double t = 0.6;
    int next_id = 1;
    const double period_hold = 0.9;
    while (t < o_.mocap_s - 4.0) {
      Episode e;
      if (o_.periodic && !eps_.empty()) {
        // The same tap again and again: every period looks alike.
        e = eps_.front();
        e.t0 = t;
        e.hold0 = t + 0.25;
        e.hold1 = e.hold0 + period_hold;
        e.t1 = e.hold1 + 0.25;
      }
      for (int attempt = 0; attempt < 200 && e.q.size() == 0; ++attempt) {
        e.mask = static_cast<unsigned>(rng_.UniformInt(1, 31));
        Eigen::VectorXd q = m.NeutralPose();
        const double yaw = -std::numbers::pi / 2 + rng_.Uniform(-0.5, 0.5);
        q.segment<3>(3) = Eigen::Vector3d(yaw, rng_.Uniform(-0.35, -0.1), std::numbers::pi);
        q.head<3>() = Eigen::Vector3d(rng_.Uniform(4, w_cm - 4), rng_.Uniform(h_cm - 2, h_cm + 8), -5.0);
        for (const char* f : {"index", "middle", "ring", "little"}) {
          q[m.DofIndex(fmt::format("{}_pip_ry", f))] = rng_.Uniform(0.2, 0.7);
          if (m.FindDof(fmt::format("{}_dip_ry", f)) >= 0) q[m.DofIndex(fmt::format("{}_dip_ry", f))] = rng_.Uniform(0.1, 0.4);
          q[m.DofIndex(fmt::format("{}_mcp_rz", f))] = rng_.Uniform(-0.1, 0.1);
        }
        q[m.DofIndex("thumb_cmc_ry")] = rng_.Uniform(0.0, 0.4);
        q[m.DofIndex("thumb_ip_ry")] = rng_.Uniform(0.0, 0.4);
        if (!PlaceFingers(&q, e.mask)) continue;
        e.slide_cm_per_s = o_.periodic ? Eigen::Vector2d::Zero() : Eigen::Vector2d(rng_.Uniform(-1.5, 1.5), rng_.Uniform(-1.5, 1.5));
        const double hold = o_.periodic ? period_hold : rng_.Uniform(0.3, 1.2);
        // Every touching tip stays on the screen during the slide.
        bool inside = true;
        kin::ForwardKinematics(m, q, &data_);
        for (int f = 0; f < 5; ++f) {
          if (!(e.mask >> f & 1u)) continue;
          for (double u : {0.0, 1.0}) {
            const Eigen::Vector2d p = data_.fingertip_world.row(f).head<2>().transpose() + u * hold * e.slide_cm_per_s;
            inside = inside && p.x() > 0.3 && p.x() < w_cm - 0.3 && p.y() > 0.3 && p.y() < h_cm - 0.3;
          }
        }
        if (!inside) continue;
        e.q = q;
        e.t0 = t;
        e.hold0 = t + 0.25;
        e.hold1 = e.hold0 + hold;
        e.t1 = e.hold1 + 0.25;
        break;
      }
      if (e.q.size() == 0) {
        t += 0.5;
        continue;
      }
      for (int f = 0; f < 5; ++f) e.id[static_cast<std::size_t>(f)] = next_id++;
      eps_.push_back(e);
      t = e.t1 + (o_.periodic ? 0.6 : rng_.Uniform(0.2, 0.8));
    }
    if (eps_.empty()) throw std::runtime_error("sim_session: no episode could be planned");
  }

  SimOptions o_;
  Rng rng_;
  kin::HandModelData data_;
  sync::TabletPose tablet_;
  std::vector<Episode> eps_;
};

// Adds dt to every time of a handpose touch CSV (a log recorded later on its clock).
inline void ShiftTouchCsv(const std::filesystem::path& path, double dt) {
  const std::string csv = handpose::testing::ReadText(path);
  std::string shifted;
  std::size_t pos = 0;
  while (pos < csv.size()) {
    std::size_t e = csv.find('\n', pos);
    if (e == std::string::npos) e = csv.size();
    std::string line = csv.substr(pos, e - pos);
    if (!line.empty() && std::isdigit(static_cast<unsigned char>(line[0]))) {
      const std::size_t comma = line.find(',');
      line = fmt::format("{:.6f}", std::stod(line.substr(0, comma)) + dt) + line.substr(comma);
    }
    shifted += line + "\n";
    pos = e + 1;
  }
  handpose::testing::WriteText(path, shifted);
}

inline SimTruth SimulateSession(const SimOptions& o, const std::filesystem::path& dir) {
  Simulator s(o);
  return s.Write(dir);
}

}  // namespace handpose::sync::test
