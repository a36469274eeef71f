#include "estimation_solve.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <exception>
#include <mutex>
#include <numbers>
#include <thread>

#include "handpose/core/progress.hpp"
#include "handpose/core/units.hpp"
#include "handpose/synth/contact_solver.hpp"

namespace handpose::synth::detail {

using kinematics::kNumFingers;

namespace {

// Ornstein-Uhlenbeck processes on a regular grid, read by linear interpolation:
// smooth, stationary drift with a given sd and correlation time per channel.
class OuGrid {
 public:
  OuGrid(double t0, double t1, double dt, const Eigen::VectorXd& sd, const Eigen::VectorXd& tau_s, Rng* rng)
      : t0_(t0), dt_(dt) {
    const Eigen::Index n = static_cast<Eigen::Index>(std::ceil((t1 - t0) / dt)) + 2;
    values_.resize(n, sd.size());
    for (Eigen::Index c = 0; c < sd.size(); ++c) {
      const double rho = std::exp(-dt / tau_s[c]);
      const double innovation = sd[c] * std::sqrt(1.0 - rho * rho);
      double x = rng->Normal(0.0, sd[c]);
      for (Eigen::Index i = 0; i < n; ++i) {
        values_(i, c) = x;
        x = rho * x + innovation * rng->Normal();
      }
    }
  }
  Eigen::VectorXd At(double t) const {
    const double pos = std::clamp((t - t0_) / dt_, 0.0, static_cast<double>(values_.rows() - 1));
    const Eigen::Index i = std::min<Eigen::Index>(static_cast<Eigen::Index>(pos), values_.rows() - 2);
    const double w = pos - static_cast<double>(i);
    return ((1.0 - w) * values_.row(i) + w * values_.row(i + 1)).transpose();
  }

 private:
  double t0_, dt_;
  Eigen::MatrixXd values_;
};

struct Sample {
  double t = 0.0;  // mocap clock
  int mocap = -1;
  int touch = -1;
};

struct SolveContext {
  const SessionPlan& plan;
  const kinematics::HandModel& model;
  const SynergyModel& syn;
  const OuGrid& processes;  // synergy drift | joint noise | wrist height, pitch, roll, yaw
  int num_synergies;
};

enum class Phase { kFree, kApproach, kContact, kLeave };
struct FingerPhase {
  Phase phase = Phase::kFree;
  int interval = -1;  // index into the episode's list for this finger
  double u = 0.0;
};

FingerPhase PhaseAt(const Episode& ep, int f, double t) {
  const auto& list = ep.contacts[static_cast<std::size_t>(f)];
  for (std::size_t i = 0; i < list.size(); ++i) {
    if (t >= list[i].on_s && t < list[i].off_s) return {Phase::kContact, static_cast<int>(i), 0.0};
  }
  for (std::size_t i = 0; i < list.size(); ++i) {
    if (t >= list[i].on_s - kApproachS && t < list[i].on_s)
      return {Phase::kApproach, static_cast<int>(i), (t - (list[i].on_s - kApproachS)) / kApproachS};
  }
  for (std::size_t i = 0; i < list.size(); ++i) {
    if (t >= list[i].off_s && t < list[i].off_s + kLeaveS)
      return {Phase::kLeave, static_cast<int>(i), (t - list[i].off_s) / kLeaveS};
  }
  return {};
}

bool OnScreen(const Eigen::Vector2d& p) {
  return p.x() >= kScreenMarginCm && p.y() >= kScreenMarginCm && p.x() <= ScreenWidthCm() - kScreenMarginCm &&
         p.y() <= ScreenHeightCm() - kScreenMarginCm;
}

Eigen::Vector2d ClampToScreen(const Eigen::Vector2d& p) {
  return {std::clamp(p.x(), kScreenMarginCm, ScreenWidthCm() - kScreenMarginCm),
          std::clamp(p.y(), kScreenMarginCm, ScreenHeightCm() - kScreenMarginCm)};
}

// The gesture of one episode: the composition of its segments' motions, each fixed
// (centre and amplitude gain that keep the contacts on the screen) when reached.
class Gesture {
 public:
  explicit Gesture(const Episode& ep) : ep_(ep), start_full_(ep.segments.size()), start_rigid_(ep.segments.size()),
                                        centre_(ep.segments.size()), gain_(ep.segments.size(), 0.0) {}

  // Fixes every segment that starts at or before t; `points` are the contact points
  // the new segment will carry (cm, T).
  template <typename PointsFn>
  void Advance(double t, PointsFn points) {
    while (next_ < ep_.segments.size() && ep_.segments[next_].start_s <= t) {
      const std::size_t j = next_;
      if (j == 0) {
        start_full_[j] = Similarity2{};
        start_rigid_[j] = Similarity2{};
      } else {
        start_full_[j] = start_full_[j - 1].Then(ep_.segments[j - 1].Relative(1.0, centre_[j - 1], gain_[j - 1]));
        start_rigid_[j] = start_rigid_[j - 1].Then(ep_.segments[j - 1].Relative(1.0, centre_[j - 1], gain_[j - 1], true));
      }
      const std::vector<Eigen::Vector2d> p = points(start_full_[j]);
      Eigen::Vector2d c = Eigen::Vector2d::Zero();
      for (const auto& x : p) c += x;
      if (!p.empty()) c /= static_cast<double>(p.size());
      centre_[j] = c;
      // Shrink the motion until every contact stays on the screen; none at all if
      // even a small one leaves it.
      gain_[j] = 0.0;
      double gain = 1.0;
      for (int attempt = 0; attempt < 12; ++attempt, gain *= 0.7) {
        bool inside = true;
        for (int k = 0; k <= 20 && inside; ++k) {
          const Similarity2 m = ep_.segments[j].Relative(k / 20.0, c, gain);
          for (const auto& x : p) inside = inside && OnScreen(m.Apply(x));
        }
        if (inside) {
          gain_[j] = gain;
          break;
        }
      }
      ++next_;
    }
  }

  Similarity2 Full(double t) const { return At(t, false); }
  Similarity2 Rigid(double t) const { return At(t, true); }

 private:
  Similarity2 At(double t, bool rigid) const {
    if (next_ == 0) return {};
    const std::size_t j = next_ - 1;
    const Segment& s = ep_.segments[j];
    const double u = (t - s.start_s) / std::max(1e-9, s.end_s - s.start_s);
    return (rigid ? start_rigid_[j] : start_full_[j]).Then(s.Relative(u, centre_[j], gain_[j], rigid));
  }

  const Episode& ep_;
  std::vector<Similarity2> start_full_, start_rigid_;
  std::vector<Eigen::Vector2d> centre_;
  std::vector<double> gain_;
  std::size_t next_ = 0;
};

struct EpisodeOutput {
  int solves = 0;
  double max_contact_error_cm = 0.0;
  double min_free_height_cm = 1e300;
};

// Solves every sample an episode owns, in time order, each warm-started from the last.
EpisodeOutput SolveEpisode(const SolveContext& ctx, std::size_t e, const std::vector<Sample>& samples, std::size_t begin,
                           std::size_t end, ContactSolver* solver, SolvedSession* out,
                           const std::vector<std::vector<int>>& interval_ids) {
  const SessionPlan& plan = ctx.plan;
  const Episode& ep = plan.episodes[e];
  const Episode* next = e + 1 < plan.episodes.size() ? &plan.episodes[e + 1] : nullptr;
  const kinematics::HandModel& model = ctx.model;
  const int n = model.num_dofs();
  const int ns = ctx.num_synergies;
  kinematics::HandModelData prior_data(model), data(model);
  Gesture gesture(ep);
  std::array<std::vector<Eigen::Vector2d>, kNumFingers> anchor;
  std::array<std::vector<bool>, kNumFingers> anchored;
  for (int f = 0; f < kNumFingers; ++f) {
    anchor[f].resize(ep.contacts[f].size());
    anchored[f].assign(ep.contacts[f].size(), false);
  }
  std::array<Eigen::Vector2d, kNumFingers> last_tip;
  bool have_last = false;
  Eigen::VectorXd q;
  EpisodeOutput result;
  const int flex = ctx.syn.FindSynergy("flexion");
  const double clearance = 1.05;

  for (std::size_t s = begin; s < end; ++s) {
    const double t = samples[s].t;
    std::array<FingerPhase, kNumFingers> phase;
    for (int f = 0; f < kNumFingers; ++f) phase[f] = PhaseAt(ep, f, t);

    // ---- the prior: synergy posture and wrist placement at time t ----
    const Eigen::VectorXd proc = ctx.processes.At(t);
    const double gap_u = next != nullptr && t > ep.leave_end_s
                             ? SmoothStep((t - ep.leave_end_s) / std::max(1e-9, next->window_start_s - ep.leave_end_s))
                             : 0.0;
    const double gap_raw = next != nullptr && t > ep.leave_end_s
                               ? std::clamp((t - ep.leave_end_s) / std::max(1e-9, next->window_start_s - ep.leave_end_s), 0.0, 1.0)
                               : 0.0;
    if (have_last) {
      gesture.Advance(t, [&](const Similarity2& g) {
        std::vector<Eigen::Vector2d> p;
        for (int f = 0; f < kNumFingers; ++f) {
          if (phase[f].phase != Phase::kContact) continue;
          const int i = phase[f].interval;
          p.push_back(anchored[f][static_cast<std::size_t>(i)] ? g.Apply(anchor[f][static_cast<std::size_t>(i)])
                                                                : ClampToScreen(last_tip[f]));
        }
        return p;
      });
    }
    const Similarity2 g_full = gesture.Full(t);
    const Similarity2 g_rigid = gesture.Rigid(t);

    Eigen::VectorXd coeff = ep.synergy + proc.head(ns);
    if (next != nullptr) coeff += gap_u * (next->synergy - ep.synergy);
    if (flex >= 0) coeff[flex] += (1.0 - gap_u) * std::clamp(2.0 * (1.0 - g_full.scale), -1.5, 1.5);
    Eigen::VectorXd prior = ctx.syn.FingerPose(coeff, proc.segment(ns, n));

    double extra = kHoverExtraCm;
    if (t >= ep.approach_start_s && t < ep.hold_start_s) {
      extra = kHoverExtraCm * (1.0 - SmoothStep((t - ep.approach_start_s) / (ep.hold_start_s - ep.approach_start_s)));
    } else if (t >= ep.hold_start_s && t < ep.last_off_s) {
      extra = 0.0;
    } else if (t >= ep.last_off_s && t < ep.leave_end_s) {
      extra = kHoverExtraCm * SmoothStep((t - ep.last_off_s) / kLeaveS);
    } else if (t >= ep.leave_end_s && next != nullptr) {
      extra = kHoverExtraCm + 2.0 * std::sin(std::numbers::pi * gap_raw);
    }
    Eigen::Vector2d root_xy = g_rigid.Apply(ep.root_xy);
    double yaw = ep.yaw_rad + g_rigid.angle;
    double wrist_h = ep.wrist_height_cm;
    if (next != nullptr) {
      root_xy += gap_u * (next->root_xy - root_xy);
      yaw += gap_u * (next->yaw_rad - yaw);
      wrist_h += gap_u * (next->wrist_height_cm - wrist_h);
    }
    const Eigen::Vector3d wrist(root_xy.x(), root_xy.y(), -(wrist_h + extra + proc[ns + n]));
    const Eigen::Matrix3d r = HandOverTablet(yaw + proc[ns + n + 3], plan.pitch_rad + proc[ns + n + 1], proc[ns + n + 2]);
    prior.head<3>() = wrist;
    prior.segment<3>(3) = ZyxFromRotation(r);
    model.ClampToLimits(prior);
    kinematics::ForwardKinematics(model, prior, &prior_data);
    if (!have_last) {
      for (int f = 0; f < kNumFingers; ++f) last_tip[f] = prior_data.fingertip_world.row(f).head<2>().transpose();
      q = prior;
      have_last = true;
      // Segments starting at the very first sample see the prior's fingertips.
      gesture.Advance(t, [&](const Similarity2&) {
        std::vector<Eigen::Vector2d> p;
        for (int f = 0; f < kNumFingers; ++f)
          if (phase[f].phase == Phase::kContact) p.push_back(ClampToScreen(last_tip[f]));
        return p;
      });
    }

    // ---- goals ----
    TipTargets targets;
    std::array<std::uint8_t, kNumFingers> state{};
    for (int f = 0; f < kNumFingers; ++f) {
      const double h_prior = std::max(-prior_data.fingertip_world(f, 2), clearance);
      switch (phase[f].phase) {
        case Phase::kFree:
          targets.goal[f] = TipGoal::kFree;
          state[f] = kLifted;
          break;
        // Fingertips set out gently and meet the surface with some speed (~20 cm/s).
        case Phase::kApproach:
          targets.goal[f] = TipGoal::kHeight;
          targets.target_cm[f] = Eigen::Vector3d(0, 0, (1.0 - phase[f].u * phase[f].u) * h_prior);
          state[f] = kApproaching;
          break;
        case Phase::kLeave:
          targets.goal[f] = TipGoal::kHeight;
          targets.target_cm[f] = Eigen::Vector3d(0, 0, (1.0 - (1.0 - phase[f].u) * (1.0 - phase[f].u)) * h_prior);
          state[f] = kLeaving;
          break;
        case Phase::kContact: {
          const auto i = static_cast<std::size_t>(phase[f].interval);
          if (!anchored[f][i]) {
            anchor[f][i] = g_full.Inverse().Apply(ClampToScreen(last_tip[f]));
            anchored[f][i] = true;
          }
          const Eigen::Vector2d p = g_full.Apply(anchor[f][i]);
          targets.goal[f] = TipGoal::kContact;
          targets.target_cm[f] = Eigen::Vector3d(p.x(), p.y(), 0.0);
          state[f] = kInContact;
          break;
        }
      }
    }

    const SolveReport rep = solver->Solve(prior, targets, &q);
    if (!rep.shortcut) ++result.solves;
    result.max_contact_error_cm = std::max(result.max_contact_error_cm, rep.max_contact_error_cm);
    result.min_free_height_cm = std::min(result.min_free_height_cm, rep.min_free_height_cm);
    kinematics::ForwardKinematics(model, q, &data);
    for (int f = 0; f < kNumFingers; ++f) last_tip[f] = data.fingertip_world.row(f).head<2>().transpose();

    if (samples[s].mocap >= 0) {
      const int i = samples[s].mocap;
      out->mocap_q.row(i) = q.transpose();
      for (int f = 0; f < kNumFingers; ++f) out->mocap_state(i, f) = state[f];
    }
    if (samples[s].touch >= 0) {
      const int k = samples[s].touch;
      out->touch_q.row(k) = q.transpose();
      out->touch_episode[k] = static_cast<int>(e);
      for (int f = 0; f < kNumFingers; ++f) {
        out->touch_state(k, f) = state[f];
        out->touch_interval(k, f) =
            state[f] == kInContact ? interval_ids[static_cast<std::size_t>(f)][static_cast<std::size_t>(phase[f].interval)] : -1;
      }
    }
  }
  return result;
}

}  // namespace

SolvedSession SolveSession(const SessionPlan& plan, const kinematics::HandModel& model, const SynergyModel& syn,
                           std::uint64_t seed, int threads) {
  const int n = model.num_dofs();
  SolvedSession out;
  const double k = 1.0 + plan.drift_ppm * 1e-6;

  // ---- samples: every mocap frame and every touch frame, on the mocap clock ----
  const int num_mocap = static_cast<int>(std::ceil(plan.mocap_end_s * kMocapRateHz));
  const int num_touch = static_cast<int>(plan.touch_time_s.size());
  out.mocap_time_s.resize(num_mocap);
  for (int i = 0; i < num_mocap; ++i) out.mocap_time_s[i] = i / kMocapRateHz;
  out.touch_time_s = Eigen::Map<const Eigen::VectorXd>(plan.touch_time_s.data(), num_touch);
  out.touch_mocap_time_s = (plan.offset_s + k * out.touch_time_s.array()).matrix();
  std::vector<Sample> samples;
  samples.reserve(static_cast<std::size_t>(num_mocap + num_touch));
  for (int i = 0; i < num_mocap; ++i) samples.push_back({out.mocap_time_s[i], i, -1});
  for (int j = 0; j < num_touch; ++j) samples.push_back({out.touch_mocap_time_s[j], -1, j});
  std::stable_sort(samples.begin(), samples.end(), [](const Sample& a, const Sample& b) { return a.t < b.t; });

  out.mocap_q.resize(num_mocap, n);
  out.mocap_state.resize(num_mocap, kNumFingers);
  out.touch_q.resize(num_touch, n);
  out.touch_state.resize(num_touch, kNumFingers);
  out.touch_interval.setConstant(num_touch, kNumFingers, -1);
  out.touch_episode.setConstant(num_touch, -1);

  // Global ids of the contact intervals (the true identity behind each touch contact).
  std::vector<std::vector<std::vector<int>>> interval_ids(plan.episodes.size());
  for (std::size_t e = 0; e < plan.episodes.size(); ++e) {
    interval_ids[e].resize(kNumFingers);
    for (int f = 0; f < kNumFingers; ++f) {
      for (std::size_t i = 0; i < plan.episodes[e].contacts[f].size(); ++i) {
        interval_ids[e][f].push_back(static_cast<int>(out.interval_episode.size()));
        out.interval_episode.push_back(static_cast<int>(e));
        out.interval_finger.push_back(f);
      }
    }
  }

  // ---- slow processes over the whole recording ----
  const int ns = static_cast<int>(syn.synergies().size());
  Eigen::VectorXd sd(ns + n + 4), tau(ns + n + 4);
  for (int i = 0; i < ns; ++i) {
    sd[i] = syn.synergies()[static_cast<std::size_t>(i)].drift_sd;
    tau[i] = 1.5;
  }
  sd.segment(ns, n) = syn.noise_sd_rad();
  tau.segment(ns, n).setConstant(0.4);
  sd.tail<4>() << 0.5, 4.0 * kRadPerDeg, 3.0 * kRadPerDeg, 4.0 * kRadPerDeg;  // wrist height, pitch, roll, yaw
  tau.tail<4>().setConstant(2.0);
  const double t0 = std::min({0.0, samples.empty() ? 0.0 : samples.front().t}) - 0.1;
  const double t1 = (samples.empty() ? 0.0 : samples.back().t) + 0.1;
  Rng process_rng = Rng::Derive(seed, plan.process_stream);
  const OuGrid processes(t0, t1, 1.0 / kMocapRateHz, sd, tau, &process_rng);
  const SolveContext ctx{plan, model, syn, processes, ns};

  // ---- episodes own contiguous runs of samples ----
  std::vector<std::size_t> first(plan.episodes.size() + 1, 0);
  for (std::size_t e = 1; e < plan.episodes.size(); ++e) {
    const double w = plan.episodes[e].window_start_s;
    first[e] = static_cast<std::size_t>(
        std::lower_bound(samples.begin(), samples.end(), w, [](const Sample& a, double v) { return a.t < v; }) - samples.begin());
  }
  first[plan.episodes.size()] = samples.size();

  std::atomic<std::size_t> next_episode{0};
  std::mutex mutex;
  std::exception_ptr error;
  Progress progress("simulating " + plan.name, static_cast<std::int64_t>(plan.episodes.size()), "trials");
  auto worker = [&]() {
    try {
      ContactSolver solver(model, syn.prior_sd());
      for (std::size_t e = next_episode++; e < plan.episodes.size(); e = next_episode++) {
        ThrowIfInterrupted();
        const EpisodeOutput r = SolveEpisode(ctx, e, samples, first[e], first[e + 1], &solver, &out, interval_ids[e]);
        std::lock_guard<std::mutex> lock(mutex);
        out.solves += r.solves;
        out.max_contact_error_cm = std::max(out.max_contact_error_cm, r.max_contact_error_cm);
        out.min_free_height_cm = std::min(out.min_free_height_cm, r.min_free_height_cm);
        progress.Advance();
      }
    } catch (...) {
      std::lock_guard<std::mutex> lock(mutex);
      if (!error) error = std::current_exception();
      next_episode = plan.episodes.size();
    }
  };
  const int num_threads = std::clamp(threads, 1, static_cast<int>(plan.episodes.size()));
  std::vector<std::thread> pool;
  for (int i = 1; i < num_threads; ++i) pool.emplace_back(worker);
  worker();
  for (auto& th : pool) th.join();
  if (error) std::rethrow_exception(error);
  progress.Finish();
  return out;
}

}  // namespace handpose::synth::detail
