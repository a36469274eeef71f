#include "grasp_timeline.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

#include <fmt/format.h>

#include "handpose/core/error.hpp"
#include "handpose/core/units.hpp"

namespace handpose::synth::grasp {
namespace {


kinematics::Pose FingerPose(const kinematics::HandModel& model, const std::map<std::string, double>& deg,
                            const std::string& where) {
  kinematics::Pose q = kinematics::Pose::Zero(model.num_dofs());
  for (const auto& [name, v] : deg) {
    const int i = model.FindDof(name);
    if (i < 0) throw ConfigError(fmt::format("{}: expected a DOF name of hand model '{}', got '{}'", where, model.name(), name));
    if (name.rfind("root_", 0) == 0) throw ConfigError(fmt::format("{}: root DOFs come from the scene, not from '{}'", where, name));
    q[i] = v * kRadPerDeg;
  }
  model.ClampToLimits(q);
  return q;
}

Eigen::Quaterniond RotationFrom(const Eigen::Vector3d& fingers, const Eigen::Vector3d& back) {
  const Eigen::Vector3d x = fingers.normalized();
  const Eigen::Vector3d z = (back - back.dot(x) * x).normalized();
  Eigen::Matrix3d r;
  r.col(0) = x;
  r.col(1) = z.cross(x);
  r.col(2) = z;
  return Eigen::Quaterniond(r);
}

enum class State { kUpright, kLying, kUpsideDown };

class Builder {
 public:
  Builder(const GraspParams& p, const kinematics::HandModel& model, int subject, const std::vector<int>& scene, Rng& rng)
      : p_(p), model_(model), subject_(p.subjects[static_cast<std::size_t>(subject)]), scene_(scene), rng_(rng) {
    const std::string file = p.source.string();
    rest_fingers_ = FingerPose(model, p.rest_pose_deg, file + ": hand.rest.pose_deg");
    open_fingers_ = FingerPose(model, p.open_pose_deg, file + ": hand.open.pose_deg");
    rest_.wrist_cm = p.hand_home_cm + Eigen::Vector3d(0, 0, 2.6);
    rest_.rotation = RotationFrom(Eigen::Vector3d::UnitY(), Eigen::Vector3d::UnitZ());
    rest_.fingers = rest_fingers_;
    hand_ = rest_;
    for (std::size_t k = 0; k < scene.size(); ++k) {
      Eigen::Isometry3d home = Eigen::Isometry3d::Identity();
      home.translation() = p.object_homes_cm[std::min(k, p.object_homes_cm.size() - 1)];
      homes_.push_back(home);
      pose_.push_back(home);
      state_.push_back(State::kUpright);
      tl_.objects.emplace_back();
    }
    gaze_ = HomeTarget();
    lead_mean_ = p.lead_mean_s + subject_.lead_offset_s;
  }

  const ObjectParams& Obj(int slot) const { return p_.objects[static_cast<std::size_t>(scene_[static_cast<std::size_t>(slot)])]; }

  GazeTarget HomeTarget() {
    GazeTarget g;
    g.point_cm = p_.gaze_home_cm + Eigen::Vector3d(rng_.Normal(0, 0.25), rng_.Normal(0, 0.25), 0);
    g.region = "home";
    return g;
  }

  GazeTarget RegionTarget(int slot, const RegionParams& r, bool scatter) {
    GazeTarget g;
    g.object = slot;
    g.point_cm = AnchorPoint(Obj(slot), r.anchor) + r.offset_cm;
    if (scatter)
      for (int i = 0; i < 3; ++i) g.point_cm[i] += rng_.Normal(0, r.sd_cm[i]);
    g.region = r.name;
    return g;
  }

  double SaccadeDuration(const GazeTarget& a, const GazeTarget& b, double t) const {
    const Eigen::Vector3d eye = p_.eye_cm;
    const Eigen::Vector3d da = (a.World(tl_.objects, t) - eye).normalized();
    const Eigen::Vector3d db = (b.World(tl_.objects, t) - eye).normalized();
    const double amp_deg = std::acos(std::clamp(da.dot(db), -1.0, 1.0)) / kRadPerDeg;
    const double ms = std::min(p_.saccade_max_ms, p_.saccade_intercept_ms + p_.saccade_ms_per_deg * amp_deg);
    return ms * 1e-3;
  }

  // Fixations on points of one target family until `until`; consecutive fixations are
  // joined by small saccades (re-fixations within the region).
  template <typename Gen>
  void FixateUntil(double until, Gen next_target, int trial) {
    while (gaze_t_ < until - 1e-9) {
      double dur = Draw(rng_, p_.fixation_s);
      if (gaze_t_ + dur > until - 0.12) dur = until - gaze_t_;
      tl_.gaze.push_back({gaze_t_, gaze_t_ + dur, false, gaze_, gaze_, trial});
      gaze_t_ += dur;
      if (gaze_t_ >= until - 1e-9) break;
      GazeTarget nt = next_target();
      const double d = std::min(SaccadeDuration(gaze_, nt, gaze_t_), std::max(0.0, until - gaze_t_));
      tl_.gaze.push_back({gaze_t_, gaze_t_ + d, true, gaze_, nt, trial});
      gaze_t_ += d;
      gaze_ = nt;
    }
  }

  // Saccade to `target` that lands exactly at `arrive`; the current fixation family
  // continues until the saccade starts.
  template <typename Gen>
  double SaccadeLanding(const GazeTarget& target, double arrive, Gen current_family, int trial_before, int trial) {
    double d = SaccadeDuration(gaze_, target, arrive);
    double start = arrive - d;
    if (start < gaze_t_) {  // no time left: land as soon as possible
      start = gaze_t_;
      arrive = start + d;
    }
    FixateUntil(start, current_family, trial_before);
    tl_.gaze.push_back({start, arrive, true, gaze_, target, trial});
    gaze_t_ = arrive;
    gaze_ = target;
    return arrive;
  }

  void SaccadeNow(const GazeTarget& target, int trial) {
    const double d = SaccadeDuration(gaze_, target, gaze_t_);
    tl_.gaze.push_back({gaze_t_, gaze_t_ + d, true, gaze_, target, trial});
    gaze_t_ += d;
    gaze_ = target;
  }

  void HandMove(double t0, double t1, const HandKey& to, double arc = 0) {
    HandSegment s;
    s.t0 = t0;
    s.t1 = t1;
    s.from = hand_;
    s.to = to;
    s.arc_cm = arc;
    tl_.hand.segments.push_back(s);
    hand_ = to;
  }

  void ObjectMove(int slot, double t0, double t1, const Eigen::Isometry3d& to, double arc = 0, double shake = 0) {
    PoseSegment s;
    s.t0 = t0;
    s.t1 = t1;
    s.from = pose_[static_cast<std::size_t>(slot)];
    s.to = to;
    s.arc_cm = arc;
    s.shake_cm = shake;
    tl_.objects[static_cast<std::size_t>(slot)].segments.push_back(s);
    pose_[static_cast<std::size_t>(slot)] = to;
  }

  HandKey GraspKey(const ClassParams& c, int slot, const Eigen::Isometry3d& object_pose) const {
    const HandTemplate& h = p_.Hand(c.hand);
    const RegionParams& contact = p_.Region(c.contact);
    HandKey k;
    const Eigen::Vector3d contact_world = object_pose * (AnchorPoint(Obj(slot), contact.anchor) + contact.offset_cm);
    k.rotation = RotationFrom(h.fingers_dir, h.back_dir);
    k.wrist_cm = contact_world + h.wrist_offset_cm;
    k.fingers = FingerPose(model_, h.pose_deg, p_.source.string() + ": hand." + h.name + ".pose_deg");
    return k;
  }
  HandKey PreKey(const HandKey& grasp, double back_cm) const {
    HandKey k = grasp;
    k.wrist_cm += back_cm * (grasp.rotation * Eigen::Vector3d::UnitZ()) - 0.3 * back_cm * (grasp.rotation * Eigen::Vector3d::UnitX());
    k.fingers = open_fingers_;
    return k;
  }

  void Rest(double dur) {
    HandMove(t_, t_ + dur, hand_);
    t_ += dur;
  }

  void ReturnHome(double dur) {
    HandMove(t_, t_ + dur, rest_, 3.0);
    t_ += dur;
  }

  Eigen::Isometry3d Pose(State s, int slot, const Eigen::Vector3d& base) const {
    Eigen::Isometry3d out = Eigen::Isometry3d::Identity();
    const ObjectParams& o = Obj(slot);
    if (s == State::kLying) {
      out.linear() = Eigen::AngleAxisd(0.5 * std::numbers::pi, Eigen::Vector3d::UnitY()).toRotationMatrix();
      out.translation() = base + Eigen::Vector3d(-0.5 * ObjectHeight(o), 0, o.body_radius_cm);
    } else if (s == State::kUpsideDown) {
      out.linear() = Eigen::AngleAxisd(std::numbers::pi, Eigen::Vector3d::UnitX()).toRotationMatrix();
      out.translation() = base + Eigen::Vector3d(0, 0, ObjectHeight(o));
    } else {
      out.translation() = base;
    }
    return out;
  }

  // One grasp: reach, touch, transport/lift, release, back off.
  void Grasp(const PlannedGrasp& g, bool vr, bool tasks) {
    const ClassParams& c = p_.classes[static_cast<std::size_t>(g.class_index)];
    const int slot = g.object;
    const ObjectParams& o = Obj(slot);
    const double ts = subject_.time_scale * c.duration_scale * o.duration_scale;
    Trial tr;
    tr.index = static_cast<int>(tl_.trials.size());
    tr.class_index = g.instructed_class >= 0 ? g.instructed_class : g.class_index;
    tr.object = slot;
    tr.task = g.task;
    if (g.extra_tries >= 2) tr.reject = "more_than_two_tries";
    else if (g.orientation_jump) tr.reject = "orientation_jump";
    else if (g.instructed_class >= 0 && g.instructed_class != g.class_index) tr.reject = "wrong_grasp";
    else if (g.reset_offset_cm > 0) tr.reject = "bottle_reset_glitch";

    if (vr) {  // the object is reset programmatically at the start of each grasp
      Eigen::Isometry3d start = homes_[static_cast<std::size_t>(slot)];
      if (g.reset_offset_cm > 0) {
        const double a = rng_.Uniform(0, 2 * std::numbers::pi);
        start.translation() += g.reset_offset_cm * Eigen::Vector3d(std::cos(a), std::sin(a), 0);
      }
      PoseSegment s;
      s.t0 = t_;
      s.t1 = t_ + 1e-3;
      s.from = start;
      s.to = start;
      tl_.objects[static_cast<std::size_t>(slot)].segments.push_back(s);
      pose_[static_cast<std::size_t>(slot)] = start;
    }
    const Eigen::Isometry3d obj0 = pose_[static_cast<std::size_t>(slot)];
    const HandKey grasp = GraspKey(c, slot, obj0);
    const HandKey pre = PreKey(grasp, 5.0);

    // Hand: reach in two phases (transport with the fingers opening, then closing on the object).
    const double reach = std::max(p_.reach_s.min, Draw(rng_, p_.reach_s) * ts);
    tr.begin_s = t_;
    double t = t_;
    for (int k = 0; k < g.extra_tries; ++k) {  // failed attempts: approach and withdraw
      HandKey miss = pre;
      miss.wrist_cm += Eigen::Vector3d(rng_.Normal(0, 2), -3, rng_.Normal(0, 2));
      HandMove(t, t + 0.6 * reach, miss, 3.0);
      t += 0.6 * reach;
      HandKey back = miss;
      back.wrist_cm += Eigen::Vector3d(4, -6, 3);
      HandMove(t, t + 0.35 * reach, back);
      t += 0.35 * reach;
    }
    HandMove(t, t + 0.7 * reach, pre, tasks ? 2.0 : 4.0);
    HandMove(t + 0.7 * reach, t + reach, grasp);
    tr.touch_s = t + reach;
    t = tr.touch_s;

    // Object handling.
    double hold = Draw(rng_, tasks ? p_.transport_s : p_.hold_s) * (tasks ? subject_.idle_scale : ts);
    Eigen::Isometry3d dest = obj0;
    double arc = Draw(rng_, p_.lift_cm), shake = 0;
    std::string transport = "lift";
    if (tasks) {
      const TaskParams& task = p_.tasks[static_cast<std::size_t>(g.task_index)];
      transport = g.transport.empty() ? task.transport : g.transport;
      const Eigen::Vector3d ground = homes_[static_cast<std::size_t>(slot)].translation();
      if (transport == "in_place") {
        dest.linear() = Eigen::AngleAxisd(rng_.Uniform(0.5, 1.5) * std::numbers::pi, Eigen::Vector3d::UnitZ()) * obj0.linear();
        arc = 0.5;
      } else if (transport == "swap" || transport == "move_closer") {
        // Toggle between the home row and a second row, so bottles stay on the table.
        const double dy = obj0.translation().y() - ground.y();
        if (transport == "swap") dest.translation().y() += dy > 1 ? -12 : 12;
        else dest.translation().y() += dy < -1 ? 10 : -10;
        arc = 6;
      } else if (transport == "lay_flat") {
        state_[static_cast<std::size_t>(slot)] = State::kLying;
        dest = Pose(State::kLying, slot, ground);
        arc = 6;
      } else if (transport == "upside_down") {
        state_[static_cast<std::size_t>(slot)] = State::kUpsideDown;
        dest = Pose(State::kUpsideDown, slot, ground);
        arc = 8;
      } else if (transport == "roll") {
        const double dy = obj0.translation().y() - ground.y() > 1 ? -8.0 : 8.0;  // back and forth
        dest.translation().y() += dy;
        dest.linear() = Eigen::AngleAxisd(dy / o.body_radius_cm, Eigen::Vector3d::UnitX()) * obj0.linear();
        arc = 0;
      } else if (transport == "stack") {
        arc = ObjectHeight(o) + 3;
      } else if (transport == "shake") {
        arc = 15;
        shake = 4;
      } else {  // lift to observe
        arc = 15;
      }
    }
    const double up = 0.08;
    ObjectMove(slot, t + up, t + hold - 0.05, dest, arc, shake);
    HandSegment attached;
    attached.t0 = t;
    attached.t1 = t + hold;
    attached.from = grasp;
    attached.to = grasp;
    attached.attached_object = slot;
    attached.object_from_hand = obj0.inverse() * [&] {
      Eigen::Isometry3d w = Eigen::Isometry3d::Identity();
      w.linear() = grasp.rotation.toRotationMatrix();
      w.translation() = grasp.wrist_cm;
      return w;
    }();
    tl_.hand.segments.push_back(attached);
    tr.release_s = t + hold;
    t = tr.release_s;
    // The hand's key at release, in the world (the object may have moved).
    HandKey at_release = grasp;
    {
      const Eigen::Isometry3d w = dest * attached.object_from_hand;
      at_release.wrist_cm = w.translation();
      at_release.rotation = Eigen::Quaterniond(w.linear());
    }
    hand_ = at_release;
    double release = Draw(rng_, p_.release_s) * ts;
    if (vr) {  // let go in midair; the bottle fades and is reset before the next grasp
      tl_.objects[static_cast<std::size_t>(slot)].hidden.emplace_back(t, std::numeric_limits<double>::infinity());
    }
    HandMove(t, t + release, PreKey(at_release, 4.0));
    t += release;
    tr.end_s = tasks ? tr.touch_s + Draw(rng_, p_.settle_s) : t;
    t_ = t;

    if (vr) {
      hidden_open_ = &tl_.objects[static_cast<std::size_t>(slot)].hidden.back();
    }
    tl_.trials.push_back(tr);
  }

  void CloseHidden() {
    if (hidden_open_) {
      hidden_open_->second = t_;
      hidden_open_ = nullptr;
    }
  }

  // The gaze around grasp `tr` (planned after the hand, which fixes the touch time).
  void GazeForTrial(Trial& tr, const PlannedGrasp& g, bool tasks, double next_begin) {
    const ClassParams& c = p_.classes[static_cast<std::size_t>(g.class_index)];
    const int slot = tr.object;
    const RegionParams* region = &p_.Region(c.gaze);
    const bool body_grasp = p_.Region(c.contact).anchor == "body";
    if (!tasks && body_grasp && subject_.body_to_neck_prob > 0 && rng_.Bernoulli(subject_.body_to_neck_prob)) {
      for (const auto& r : p_.regions)
        if (r.anchor == "neck") region = &r;
    }
    // Where the eyes go before contact: the grasp site, or (tasks) a task location.
    GazeTarget target = RegionTarget(slot, *region, true);
    bool on_grasp = true;
    if (tasks && g.task_index >= 0) {
      const TaskParams& task = p_.tasks[static_cast<std::size_t>(g.task_index)];
      if (task.gaze != "grasp" && !rng_.Bernoulli(task.grasp_fixation_prob)) {
        on_grasp = false;
        target = TaskTarget(task, slot);
      }
    }
    tr.gaze_on_grasp = on_grasp;
    tr.gaze_region = target.region;
    tr.gaze_point_cm = target.point_cm;
    double lead = std::clamp(rng_.Normal(lead_mean_, p_.lead_sd_s), p_.lead_min_s, p_.lead_max_s);
    const double arrive_wanted = tr.touch_s - lead;
    auto home_family = [this, tasks] { return tasks ? Jitter(gaze_, 0.4) : HomeTarget(); };
    const int trial = tr.index;
    const double arrive = SaccadeLanding(target, std::max(arrive_wanted, gaze_t_ + 0.12), home_family, -1, trial);
    tr.fixation_onset_s = arrive;
    tr.lead_s = tr.touch_s - arrive;
    // Fixations on the target region until a while after contact.
    double dwell_until;
    if (!tasks && rng_.Bernoulli(subject_.hold_fixation_prob)) dwell_until = tr.release_s;
    else dwell_until = tasks ? tr.release_s - 0.2 : tr.touch_s + Draw(rng_, p_.post_touch_dwell_s);
    const RegionParams& reg = *region;
    FixateUntil(std::max(dwell_until, gaze_t_ + 0.15), [&] {
      if (!on_grasp) return Jitter(gaze_, 0.4);
      return RegionTarget(slot, reg, true);
    }, trial);
    if (tasks) return;
    // Gaze diverges after contact: a few fixations elsewhere, then back to the gaze home.
    const double home_at = std::min(next_begin - 0.2, tr.end_s + Draw(rng_, p_.gaze_return_s));
    const int n = rng_.UniformInt(p_.diverge_fixations_min, p_.diverge_fixations_max);
    for (int k = 0; k < n && gaze_t_ + 0.25 < home_at; ++k) {
      SaccadeNow(ElsewhereTarget(slot, tr), -1);
      FixateUntil(std::min(home_at, gaze_t_ + Draw(rng_, p_.fixation_s) * 1.2), [&] { return Jitter(gaze_, 0.3); }, -1);
    }
    if (gaze_t_ < home_at) FixateUntil(home_at, [&] { return Jitter(gaze_, 0.3); }, -1);
    SaccadeNow(HomeTarget(), -1);
  }

  GazeTarget Jitter(const GazeTarget& g, double sd) {
    GazeTarget out = g;
    for (int i = 0; i < 3; ++i) out.point_cm[i] += rng_.Normal(0, sd);
    return out;
  }

  GazeTarget ElsewhereTarget(int slot, const Trial& tr) {
    GazeTarget g;
    const int pick = rng_.UniformInt(0, 3);
    const double t = gaze_t_;
    if (pick == 0) {  // the hand
      g.point_cm = tl_.hand.At(t, model_, tl_.objects).segment<3>(0);
      g.region = "hand";
    } else if (pick == 1) {  // the object's top
      g.object = slot;
      g.point_cm = AnchorPoint(Obj(slot), "top") + Eigen::Vector3d(rng_.Normal(0, 1), 0, 2);
      g.region = "object_top";
    } else if (pick == 2) {  // the put-down spot on the table
      g.point_cm = homes_[static_cast<std::size_t>(slot)].translation() + Eigen::Vector3d(rng_.Normal(0, 3), rng_.Normal(-4, 2), 0);
      g.region = "table";
    } else {  // somewhere in the scene
      g.point_cm = Eigen::Vector3d(rng_.Uniform(-30, 30), rng_.Uniform(25, 70), 0);
      g.region = "scene";
    }
    (void)tr;
    return g;
  }

  GazeTarget TaskTarget(const TaskParams& task, int slot) {
    GazeTarget g;
    const Eigen::Vector3d here = pose_[static_cast<std::size_t>(slot)].translation();
    const int n = static_cast<int>(scene_.size());
    const int other = n > 1 ? (slot + 1 < n ? slot + 1 : slot - 1) : slot;
    const Eigen::Vector3d there = pose_[static_cast<std::size_t>(other)].translation();
    if (task.gaze == "between") {  // the contact point between two bottles
      g.point_cm = 0.5 * (here + there) + Eigen::Vector3d(0, 0, 0.6 * ObjectHeight(Obj(slot))) +
                   Eigen::Vector3d(rng_.Normal(0, 1), 0, rng_.Normal(0, 2));
      g.region = "task_between";
    } else if (task.gaze == "destination") {
      g.point_cm = homes_[static_cast<std::size_t>(slot)].translation() +
                   Eigen::Vector3d(rng_.Normal(0, 3), rng_.Normal(8, 3), 0);
      g.region = "task_destination";
    } else {  // label: on the bottle, offset towards its label band
      g.object = slot;
      const ObjectParams& o = Obj(slot);
      g.point_cm = Eigen::Vector3d(rng_.Normal(0, 0.6 * o.body_radius_cm), -o.body_radius_cm,
                                   0.5 * (o.label_from + o.label_to) * o.body_height_cm + rng_.Normal(0, 1));
      g.region = "task_label";
    }
    return g;
  }

  double& t() { return t_; }
  Timeline& tl() { return tl_; }
  const kinematics::Pose& rest_fingers() const { return rest_fingers_; }
  const HandKey& rest() const { return rest_; }
  double gaze_t() const { return gaze_t_; }
  template <typename Gen>
  void GazeHoldUntil(double until, Gen gen) { FixateUntil(until, gen, -1); }
  GazeTarget CurrentGaze() const { return gaze_; }

 private:
  const GraspParams& p_;
  const kinematics::HandModel& model_;
  const SubjectParams& subject_;
  std::vector<int> scene_;
  Rng& rng_;
  Timeline tl_;
  HandKey rest_, hand_;
  kinematics::Pose rest_fingers_, open_fingers_;
  std::vector<Eigen::Isometry3d> homes_, pose_;
  std::vector<State> state_;
  double t_ = 0, gaze_t_ = 0, lead_mean_ = 0;
  GazeTarget gaze_;
  std::pair<double, double>* hidden_open_ = nullptr;
};

}  // namespace

BuiltTimeline BuildTimeline(const GraspParams& p, const kinematics::HandModel& model, int subject,
                            const std::vector<PlannedGrasp>& plan, const std::vector<int>& scene, Rng& rng) {
  const bool vr = p.experiment == "vr";
  const bool tasks = p.experiment == "tasks";
  Builder b(p, model, subject, scene, rng);
  const SubjectParams& sp = p.subjects[static_cast<std::size_t>(subject)];
  BuiltTimeline out;
  // Hand first (it fixes every touch time), gaze second.
  std::vector<double> next_begin;
  b.Rest(Draw(rng, p.rest_s) * sp.idle_scale);
  for (std::size_t i = 0; i < plan.size(); ++i) {
    const PlannedGrasp& g = plan[i];
    if (tasks && g.first_of_task && i > 0) {  // between tasks: back home, read the next instruction
      b.ReturnHome(Draw(rng, p.return_s));
      b.Rest(Draw(rng, p.rest_s) * sp.idle_scale);
    }
    b.CloseHidden();
    b.Grasp(g, vr, tasks);
    if (tasks) {
      b.Rest(rng.Uniform(0.15, 0.5));  // moved away from the previous object before the next reach
    } else {
      b.ReturnHome(Draw(rng, p.return_s) * sp.idle_scale);
      b.Rest(Draw(rng, p.rest_s) * sp.idle_scale);
    }
  }
  if (tasks) b.ReturnHome(Draw(rng, p.return_s));
  b.Rest(0.5);
  b.CloseHidden();
  Timeline& tl = b.tl();
  tl.duration_s = b.t();
  for (std::size_t i = 0; i < tl.trials.size(); ++i) {
    const double nb = i + 1 < tl.trials.size() ? tl.trials[i + 1].begin_s : tl.duration_s;
    b.GazeForTrial(tl.trials[i], plan[i], tasks, nb);
  }
  b.GazeHoldUntil(tl.duration_s + 0.5, [&] { return b.CurrentGaze(); });
  // Blinks: a Poisson process, suppressed around the landing on a grasp or task target
  // (visually guided phases) so the fixation onset stays observable.
  double t = 0;
  while (p.blink_rate_hz > 0) {
    t += -std::log(1 - rng.Uniform()) / p.blink_rate_hz;
    if (t >= tl.duration_s) break;
    const double d = Draw(rng, p.blink_s);
    bool clear = true;
    for (const Trial& tr : tl.trials)
      if (t + d > tr.fixation_onset_s - 0.25 && t < tr.fixation_onset_s + 0.3) clear = false;
    if (clear) tl.blinks.push_back({t, t + d});
    t += d;
  }
  // VR tracking jumps: a short orientation flip during the reach.
  for (std::size_t i = 0; i < plan.size(); ++i) {
    if (!plan[i].orientation_jump) continue;
    const Trial& tr = tl.trials[i];
    const double t0 = tr.begin_s + rng.Uniform(0.2, 0.8) * (tr.touch_s - tr.begin_s);
    out.jumps.push_back({t0, t0 + rng.Uniform(0.08, 0.25), rng.Uniform(60, 140) * (rng.Bernoulli(0.5) ? 1 : -1)});
  }
  out.rest_pose = ComposePose(model, b.rest());
  out.timeline = std::move(tl);
  return out;
}

Camera HeadTrack::At(const GraspParams& p, double t) const {
  const double f = std::clamp(t / dt, 0.0, static_cast<double>(position.size() - 1));
  const std::size_t i = std::min(static_cast<std::size_t>(f), position.size() - 2);
  const double a = f - static_cast<double>(i);
  const Eigen::Vector3d pos = (1 - a) * position[i] + a * position[i + 1];
  const Eigen::Vector2d yp = (1 - a) * yaw_pitch[i] + a * yaw_pitch[i + 1];
  return MakeCamera(p, pos, yp.x(), yp.y());
}

HeadTrack BuildHead(const GraspParams& p, const Timeline& tl, Rng& rng) {
  HeadTrack h;
  const std::size_t n = static_cast<std::size_t>(std::ceil((tl.duration_s + 1.0) / h.dt)) + 2;
  const Eigen::Vector2d base(0.0, p.camera_pitch_deg * kRadPerDeg);
  const Eigen::Vector2d base_look = base;
  double ph[6];
  for (double& v : ph) v = rng.Uniform(0, 2 * std::numbers::pi);
  const double sway = p.head_sway_deg * kRadPerDeg;
  Eigen::Vector2d state = base;
  std::size_t ev = 0;
  const double k = 1 - std::exp(-h.dt / p.head_lag_s);
  for (std::size_t i = 0; i < n; ++i) {
    const double t = static_cast<double>(i) * h.dt;
    while (ev + 1 < tl.gaze.size() && tl.gaze[ev].t1 <= t) ++ev;
    Eigen::Vector2d target = base;
    if (!tl.gaze.empty()) {
      const Eigen::Vector3d w = tl.gaze[ev].target.World(tl.objects, t);
      Eigen::Vector2d yp = YawPitch(p.eye_cm, w);
      target = base + p.head_follow * (yp - base_look);
    }
    state += k * (target - state);
    const Eigen::Vector2d s(sway * (0.6 * std::sin(0.31 * 2 * std::numbers::pi * t + ph[0]) + 0.4 * std::sin(0.83 * 2 * std::numbers::pi * t + ph[1])),
                            sway * (0.6 * std::sin(0.23 * 2 * std::numbers::pi * t + ph[2]) + 0.4 * std::sin(0.71 * 2 * std::numbers::pi * t + ph[3])));
    h.yaw_pitch.push_back(state + s);
    h.position.push_back(p.eye_cm + Eigen::Vector3d(0.4 * std::sin(0.2 * 2 * std::numbers::pi * t + ph[4]), 0.4 * std::sin(0.17 * 2 * std::numbers::pi * t + ph[5]), 0));
  }
  return h;
}

}  // namespace handpose::synth::grasp
