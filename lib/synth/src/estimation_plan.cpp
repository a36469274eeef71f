#include "estimation_plan.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "handpose/core/error.hpp"
#include "handpose/core/units.hpp"
#include "handpose/touch/touch_log.hpp"

namespace handpose::synth::detail {

using kinematics::kNumFingers;

namespace {

constexpr double kTwoPi = 2.0 * std::numbers::pi;

Eigen::Matrix2d Rot2(double a) {
  Eigen::Matrix2d r;
  r << std::cos(a), -std::sin(a), std::sin(a), std::cos(a);
  return r;
}

// 0.5 * (sin(2 pi c u + phase) - sin(phase)): 0 at u = 0, within [-1, 1].
double Wave(double u, double cycles, double phase) {
  return 0.5 * (std::sin(kTwoPi * cycles * u + phase) - std::sin(phase));
}

}  // namespace

Eigen::Vector2d Similarity2::Apply(const Eigen::Vector2d& p) const { return scale * (Rot2(angle) * p) + t; }

Similarity2 Similarity2::Then(const Similarity2& after) const {
  Similarity2 r;
  r.scale = after.scale * scale;
  r.angle = after.angle + angle;
  r.t = after.Apply(t);
  return r;
}

Similarity2 Similarity2::Inverse() const {
  Similarity2 r;
  r.scale = 1.0 / scale;
  r.angle = -angle;
  r.t = -(r.scale * (Rot2(r.angle) * t));
  return r;
}

const char* MotionName(MotionKind kind) {
  switch (kind) {
    case MotionKind::kMove: return "move";
    case MotionKind::kGrasp: return "grasp";
    case MotionKind::kRotate: return "rotate";
    case MotionKind::kMixed: return "mixed";
    case MotionKind::kClay: return "clay";
  }
  return "?";
}

Similarity2 Segment::Relative(double u, const Eigen::Vector2d& centre, double gain, bool rigid) const {
  u = std::clamp(u, 0.0, 1.0);
  const Eigen::Vector2d side(-dir.y(), dir.x());
  const Eigen::Vector2d d = gain * (move_cm * Wave(u, cycles, phase_move) * dir +
                                    side_cm * Wave(u, side_cycles, phase_side) * side);
  Similarity2 m;
  m.angle = gain * rotate_rad * Wave(u, cycles, phase_rot);
  m.scale = rigid ? 1.0 : 1.0 - gain * pinch * Wave(u, cycles, phase_pinch);
  // p -> s R (p - c) + c + d
  m.t = centre + d - m.scale * (Rot2(m.angle) * centre);
  return m;
}

double SmoothStep(double u) {
  u = std::clamp(u, 0.0, 1.0);
  return u * u * (3.0 - 2.0 * u);
}

Eigen::Matrix3d RotationZyx(double rz, double ry, double rx) {
  return (Eigen::AngleAxisd(rz, Eigen::Vector3d::UnitZ()) * Eigen::AngleAxisd(ry, Eigen::Vector3d::UnitY()) *
          Eigen::AngleAxisd(rx, Eigen::Vector3d::UnitX()))
      .toRotationMatrix();
}

Eigen::Vector3d ZyxFromRotation(const Eigen::Matrix3d& r) {
  const double ry = std::asin(std::clamp(-r(2, 0), -1.0, 1.0));
  const double rz = std::atan2(r(1, 0), r(0, 0));
  const double rx = std::atan2(r(2, 1), r(2, 2));
  return {rz, ry, rx};
}

Eigen::Matrix3d HandOverTablet(double yaw, double pitch, double roll) {
  // Hand x (to the middle fingertip) along -y_T, hand z (back of the hand) along -z_T
  // (up), hand y = z x x (thumb side) along -x_T: a right hand, palm down, thumb left.
  Eigen::Matrix3d base;
  base.col(0) = Eigen::Vector3d(0, -1, 0);
  base.col(1) = Eigen::Vector3d(-1, 0, 0);
  base.col(2) = Eigen::Vector3d(0, 0, -1);
  return Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix() * base *
         Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitY()).toRotationMatrix() *
         Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitX()).toRotationMatrix();
}

int PopCount(unsigned mask) {
  int n = 0;
  for (; mask != 0; mask &= mask - 1) ++n;
  return n;
}

bool IsTrainingCombination(unsigned mask) {
  const auto& c = TrainingCombinations();
  return std::find(c.begin(), c.end(), mask) != c.end();
}

std::string MaskName(unsigned mask) {
  static constexpr char kLetters[] = "TIMRL";
  std::string s;
  for (int f = 0; f < kNumFingers; ++f) s += (mask >> f) & 1u ? kLetters[f] : '-';
  return s;
}

double ScreenWidthCm() { return io::DeviceGeometry::IPad2().width_in * kCmPerInch; }
double ScreenHeightCm() { return io::DeviceGeometry::IPad2().height_in * kCmPerInch; }

namespace {

Eigen::VectorXd AssemblePrior(const kinematics::HandModel& model, const Eigen::VectorXd& fingers,
                              const Eigen::Vector3d& root_cm, const Eigen::Matrix3d& root_r) {
  Eigen::VectorXd q = fingers;
  q.head<3>() = root_cm;
  q.segment<3>(3) = ZyxFromRotation(root_r);
  (void)model;
  return q;
}

// Places an episode: the wrist height that puts the combination's fingertips on the
// plane in the prior posture, and a wrist position that lands their centroid at a
// random point from which the hand fits on the screen.
void PlaceEpisode(const kinematics::HandModel& model, const SynergyModel& syn, double pitch, unsigned contact_mask,
                  unsigned fit_mask, Rng* rng, Episode* ep) {
  kinematics::HandModelData data(model);
  const Eigen::VectorXd fingers = syn.FingerPose(ep->synergy, Eigen::VectorXd::Zero(model.num_dofs()));
  Eigen::VectorXd q = AssemblePrior(model, fingers, Eigen::Vector3d::Zero(), HandOverTablet(ep->yaw_rad, pitch, 0.0));
  model.ClampToLimits(q);
  kinematics::ForwardKinematics(model, q, &data);
  double z_sum = 0.0;
  Eigen::Vector2d c = Eigen::Vector2d::Zero();
  Eigen::Vector2d lo = Eigen::Vector2d::Constant(1e9), hi = Eigen::Vector2d::Constant(-1e9);
  for (int f = 0; f < kNumFingers; ++f) {
    const Eigen::Vector3d tip = data.fingertip_world.row(f).transpose();
    if ((contact_mask >> f) & 1u) {
      z_sum += tip.z();
      c += tip.head<2>();
    }
    if ((fit_mask >> f) & 1u) {
      lo = lo.cwiseMin(tip.head<2>());
      hi = hi.cwiseMax(tip.head<2>());
    }
  }
  const int n = PopCount(contact_mask);
  c /= n;
  ep->wrist_height_cm = std::clamp(z_sum / n, 2.0, 12.0);
  const Eigen::Vector2d screen(ScreenWidthCm(), ScreenHeightCm());
  Eigen::Vector2d target;
  for (int k = 0; k < 2; ++k) {
    const double a = kScreenMarginCm + 0.5 + (c[k] - lo[k]);
    const double b = screen[k] - kScreenMarginCm - 0.5 - (hi[k] - c[k]);
    if (a >= b) {
      target[k] = 0.5 * (a + b);
    } else {  // the middle 60 % leaves room for the motion
      const double mid = 0.5 * (a + b), half = 0.3 * (b - a);
      target[k] = rng->Uniform(mid - half, mid + half);
    }
  }
  ep->root_xy = target - c;
}

Eigen::VectorXd DrawSynergy(const SynergyModel& syn, Rng* rng) {
  Eigen::VectorXd z(static_cast<Eigen::Index>(syn.synergies().size()));
  for (Eigen::Index k = 0; k < z.size(); ++k) z[k] = rng->Normal(0.0, syn.synergies()[static_cast<std::size_t>(k)].trial_sd);
  return z;
}

double Uniform(Rng* rng, double lo, double hi) { return rng->Uniform(lo, hi); }

// A training trial's motion, amplitudes shrunk for short (scaled-down) trials.
Segment TrainingMotion(MotionKind kind, double start, double end, unsigned mask, Rng* rng) {
  Segment s;
  s.start_s = start;
  s.end_s = end;
  s.mask = mask;
  s.kind = kind;
  const double duration = end - start;
  const double a = Uniform(rng, 0.0, 2.0 * std::numbers::pi);
  s.dir = Eigen::Vector2d(std::cos(a), std::sin(a));
  s.cycles = std::max(1.0, std::round(duration / 1.6));
  s.side_cycles = s.cycles * 2.0;
  s.phase_move = -std::numbers::pi / 2;  // (1 - cos): out and back
  s.phase_side = 0.0;
  s.phase_rot = 0.0;                     // sin: both ways
  s.phase_pinch = -std::numbers::pi / 2; // close and open again
  switch (kind) {
    case MotionKind::kMove:
      s.move_cm = Uniform(rng, 2.0, 5.0);
      s.side_cm = 0.2 * s.move_cm;
      break;
    case MotionKind::kGrasp:
      s.pinch = Uniform(rng, 0.15, 0.3);
      s.move_cm = Uniform(rng, 0.0, 0.6);
      break;
    case MotionKind::kRotate:
      s.rotate_rad = Uniform(rng, 15.0, 35.0) * kRadPerDeg * 2.0;
      s.move_cm = Uniform(rng, 0.0, 0.6);
      break;
    case MotionKind::kMixed:
    case MotionKind::kClay:
      s.move_cm = Uniform(rng, 1.0, 3.0);
      s.rotate_rad = Uniform(rng, 8.0, 20.0) * kRadPerDeg * 2.0;
      s.pinch = Uniform(rng, 0.05, 0.15);
      s.side_cm = 0.3 * s.move_cm;
      break;
  }
  // A fraction of a cycle in a very short trial moves proportionally less.
  const double shrink = std::min(1.0, duration / 1.0);
  s.move_cm *= shrink;
  s.side_cm *= shrink;
  s.rotate_rad *= shrink;
  s.pinch *= shrink;
  return s;
}

Segment ClayMotion(double start, double end, unsigned mask, Rng* rng) {
  Segment s;
  s.start_s = start;
  s.end_s = end;
  s.mask = mask;
  s.kind = MotionKind::kClay;
  const double a = Uniform(rng, 0.0, 2.0 * std::numbers::pi);
  s.dir = Eigen::Vector2d(std::cos(a), std::sin(a));
  s.cycles = Uniform(rng, 0.3, 1.5);
  s.side_cycles = Uniform(rng, 0.3, 1.5);
  s.phase_move = Uniform(rng, -std::numbers::pi, std::numbers::pi);
  s.phase_side = Uniform(rng, -std::numbers::pi, std::numbers::pi);
  s.phase_rot = Uniform(rng, -std::numbers::pi, std::numbers::pi);
  s.phase_pinch = Uniform(rng, -std::numbers::pi, std::numbers::pi);
  s.move_cm = Uniform(rng, 0.5, 3.0);
  s.side_cm = Uniform(rng, 0.0, 1.5);
  s.rotate_rad = PopCount(mask) >= 2 ? Uniform(rng, 0.0, 25.0) * kRadPerDeg : 0.0;
  s.pinch = PopCount(mask) >= 2 ? Uniform(rng, 0.0, 0.25) : 0.0;
  return s;
}

// Contact onsets are staggered by up to 50 ms, as fingers never land at once.
constexpr double kStaggerS = 0.05;

unsigned RandomSubset(Rng* rng) { return static_cast<unsigned>(rng->UniformInt(1, 31)); }

}  // namespace

SessionPlan PlanSession(const std::string& name, const EstimationOptions& options, const kinematics::HandModel& model,
                        const SynergyModel& syn) {
  const bool training = name == "train";
  if (!training && name != "test") throw UsageError("unknown session '" + name + "' (expected train or test)");
  SessionPlan plan;
  plan.name = name;
  plan.training = training;
  const std::uint64_t session_stream = training ? 1 : 2;
  Rng rng = Rng::Derive(options.seed, 100 + session_stream);
  Rng pair_rng = Rng::Derive(options.seed, 100);  // shared by both sessions (the lab)
  plan.sensor_stream = 200 + session_stream;
  plan.process_stream = 300 + session_stream;
  const double scale = options.scale;

  // ---- clocks ------------------------------------------------------------------
  plan.offset_s = options.offset_s ? *options.offset_s : rng.Uniform(-20.0, 20.0);
  plan.drift_ppm = (rng.Bernoulli(0.5) ? 1.0 : -1.0) * rng.Uniform(10.0, 80.0);
  const double day0 = 1394640000.0 + std::floor(pair_rng.Uniform(0.0, 3.0e7));  // spring 2014 onwards
  plan.epoch_unix_s = training ? day0 : day0 + 86400.0 * rng.UniformInt(1, 6) + std::floor(rng.Uniform(0.0, 7200.0));

  // ---- the tablet in the lab: one placement, re-placed slightly on the test day ----
  double yaw = pair_rng.Uniform(-std::numbers::pi, std::numbers::pi);
  Eigen::Vector3d t_mm(pair_rng.Uniform(-400.0, 400.0), pair_rng.Uniform(-400.0, 400.0), pair_rng.Uniform(700.0, 800.0));
  if (!training) {
    yaw += rng.Normal(0.0, 3.0 * kRadPerDeg);
    t_mm += Eigen::Vector3d(rng.Normal(0.0, 15.0), rng.Normal(0.0, 15.0), rng.Normal(0.0, 2.0));
  }
  const double tilt_x = rng.Normal(0.0, 0.5 * kRadPerDeg), tilt_y = rng.Normal(0.0, 0.5 * kRadPerDeg);
  // z_T points into the tablet, the lab's z up: a half turn about x, then the yaw.
  plan.mocap_from_tablet_r = RotationZyx(yaw, tilt_y, std::numbers::pi + tilt_x);
  plan.mocap_from_tablet_t_mm = t_mm;

  // ---- marker placement on the subject's hand (re-attached every session) ------------
  for (int m = 0; m < model.num_markers(); ++m) {
    plan.marker_offset_cm.emplace_back(rng.Normal(0.0, 0.2), rng.Normal(0.0, 0.2), rng.Normal(0.0, 0.1));
  }
  plan.pitch_rad = rng.Uniform(15.0, 25.0) * kRadPerDeg;

  // ---- the script ------------------------------------------------------------------
  const double lead_s = rng.Uniform(1.0, 2.0);
  const double script_start = std::max(0.0, plan.offset_s) + lead_s;
  const double gap_scale = std::clamp(scale, 0.25, 1.0);
  double t = script_start;
  const auto& combos = TrainingCombinations();

  auto new_episode = [&](unsigned mask, const std::string& kind, double pre_hover) {
    Episode ep;
    ep.index = static_cast<int>(plan.episodes.size());
    ep.kind = kind;
    ep.mask = mask;
    ep.window_start_s = t;
    ep.approach_start_s = t + pre_hover;
    ep.hold_start_s = ep.approach_start_s + kApproachS + kStaggerS;
    ep.synergy = DrawSynergy(syn, &rng);
    ep.yaw_rad = rng.Uniform(-15.0, 15.0) * kRadPerDeg;
    return ep;
  };
  auto close_episode = [&](Episode* ep) {
    ep->first_on_s = 1e300;
    ep->last_off_s = -1e300;
    for (const auto& list : ep->contacts) {
      for (const Interval& iv : list) {
        ep->first_on_s = std::min(ep->first_on_s, iv.on_s);
        ep->last_off_s = std::max(ep->last_off_s, iv.off_s);
      }
    }
    ep->leave_end_s = ep->last_off_s + kLeaveS;
    t = ep->leave_end_s + rng.Uniform(0.8, 1.6) * gap_scale;
  };

  if (training) {
    // 41 trials: four per combination (move, grasp, rotate, mixed) and a fifth
    // five-finger grasp; each combination recorded as one block, as in a session.
    std::vector<std::pair<unsigned, MotionKind>> trials;
    const MotionKind kinds[4] = {MotionKind::kMove, MotionKind::kGrasp, MotionKind::kRotate, MotionKind::kMixed};
    for (unsigned mask : combos) {
      for (MotionKind k : kinds) trials.emplace_back(mask, k);
      if (mask == 0x1Fu) trials.emplace_back(mask, MotionKind::kGrasp);
    }
    // Full-combination frames per trial: random lengths summing to the protocol total.
    const int total = std::max(static_cast<int>(trials.size()) * 3,
                               static_cast<int>(std::lround(kTrainingPostures * scale)));
    std::vector<double> w(trials.size());
    for (double& x : w) x = rng.Uniform(0.7, 1.3);
    double wsum = 0.0;
    for (double x : w) wsum += x;
    std::vector<int> frames(trials.size());
    int assigned = 0;
    for (std::size_t i = 0; i < trials.size(); ++i) {
      frames[i] = std::max(3, static_cast<int>(std::floor(total * w[i] / wsum)));
      assigned += frames[i];
    }
    for (std::size_t i = 0; assigned < total; i = (i + 1) % trials.size(), ++assigned) ++frames[i];

    for (std::size_t i = 0; i < trials.size(); ++i) {
      const auto [mask, kind] = trials[i];
      Episode ep = new_episode(mask, std::string("train:") + MotionName(kind), i == 0 ? 0.0 : 0.2);
      const double hold = frames[i] / kTouchRateHz;
      ep.hold_end_s = ep.hold_start_s + hold;
      for (int f = 0; f < kNumFingers; ++f) {
        if (!((mask >> f) & 1u)) continue;
        ep.contacts[f].push_back({ep.hold_start_s - rng.Uniform(0.0, kStaggerS), ep.hold_end_s + rng.Uniform(0.0, kStaggerS)});
      }
      ep.segments.push_back(TrainingMotion(kind, ep.hold_start_s, ep.hold_end_s, mask, &rng));
      PlaceEpisode(model, syn, plan.pitch_rad, mask, mask, &rng, &ep);
      close_episode(&ep);
      plan.episodes.push_back(std::move(ep));
    }
  } else {
    // Free-form "clay" gestures: contact sets change one finger at a time; episodes
    // until the frames in training combinations reach the thesis's count.
    const double target = kTestKeptFrames * scale;
    const double seg_scale = std::clamp(4.0 * scale, 0.15, 1.0);
    double kept = 0.0;
    while (kept < target) {
      unsigned mask = rng.Bernoulli(0.75) ? combos[static_cast<std::size_t>(rng.UniformInt(0, 9))] : RandomSubset(&rng);
      Episode ep = new_episode(mask, "test:clay", plan.episodes.empty() ? 0.0 : 0.2);
      const int num_segments = rng.UniformInt(2, 5);
      double b = ep.hold_start_s;
      std::array<double, kNumFingers> on{};
      for (int f = 0; f < kNumFingers; ++f) on[f] = b - rng.Uniform(0.0, kStaggerS);
      for (int j = 0; j < num_segments; ++j) {
        const double len = std::max(0.55, rng.Uniform(0.8, 2.2) * seg_scale);
        ep.segments.push_back(ClayMotion(b, b + len, mask, &rng));
        if (IsTrainingCombination(mask)) kept += len * kTouchRateHz;
        b += len;
        if (j + 1 == num_segments || kept >= target) break;  // stop once the count is reached
        // Add or lift one finger; never lift the last one.
        const int n = PopCount(mask);
        const bool add = n == 1 || (n < 5 && rng.Bernoulli(0.5));
        std::vector<int> candidates;
        for (int f = 0; f < kNumFingers; ++f) {
          if ((((mask >> f) & 1u) != 0) != add) candidates.push_back(f);
        }
        const int f = candidates[static_cast<std::size_t>(rng.UniformInt(0, static_cast<int>(candidates.size()) - 1))];
        if (add) {
          on[f] = b;
          mask |= 1u << f;
        } else {
          ep.contacts[f].push_back({on[f], b});
          mask &= ~(1u << f);
        }
      }
      for (int f = 0; f < kNumFingers; ++f) {
        if ((mask >> f) & 1u) ep.contacts[f].push_back({on[f], b + rng.Uniform(0.0, kStaggerS)});
      }
      ep.hold_end_s = b;
      PlaceEpisode(model, syn, plan.pitch_rad, ep.mask, 0x1Fu, &rng, &ep);
      close_episode(&ep);
      plan.episodes.push_back(std::move(ep));
    }
  }

  // ---- recording extents ---------------------------------------------------------
  const double script_end = plan.episodes.back().leave_end_s;
  plan.mocap_end_s = script_end + rng.Uniform(0.5, 2.0);
  const double touch_end_mocap = script_end + rng.Uniform(0.5, 2.0);
  const double k = 1.0 + plan.drift_ppm * 1e-6;
  const double touch_end = (touch_end_mocap - plan.offset_s) / k;
  // The iPad samples at ~60 Hz on its own clock: +-1 ms jitter per frame and an
  // occasional dropped frame, so frame intervals are never exactly 1/60 s.
  for (long i = 0;; ++i) {
    double tt = i / kTouchRateHz;
    if (i > 0) tt += std::clamp(rng.Normal(0.0, 0.001), -0.003, 0.003);
    if (tt > touch_end) break;
    if (i > 0 && rng.Bernoulli(0.005)) continue;
    plan.touch_time_s.push_back(tt);
  }
  return plan;
}

}  // namespace handpose::synth::detail
