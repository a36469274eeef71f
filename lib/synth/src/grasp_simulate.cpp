// Orchestration of the grasp simulators: the protocol per experiment and scale, then per
// recording the timeline, the device streams (video, gaze, Leap, boxes) and the truth.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <functional>
#include <memory>
#include <numeric>
#include <optional>
#include <set>

#include <fmt/format.h>
#include <fmt/ranges.h>
#include <opencv2/core.hpp>

#include "grasp_internal.hpp"
#include "grasp_params.hpp"
#include "grasp_timeline.hpp"
#include "handpose/core/config_dir.hpp"
#include "handpose/core/atomic_file.hpp"
#include "handpose/core/error.hpp"
#include "handpose/core/logging.hpp"
#include "handpose/core/progress.hpp"
#include "handpose/core/units.hpp"
#include "handpose/io/h5_file.hpp"
#include "handpose/synth/grasp.hpp"
#include "handpose/synth/grasp_writers.hpp"


namespace handpose::synth {
namespace fs = std::filesystem;
using namespace grasp;

GraspExperiment ParseGraspExperiment(const std::string& name) {
  if (name == "bottles") return GraspExperiment::kBottles;
  if (name == "stick") return GraspExperiment::kStick;
  if (name == "tasks") return GraspExperiment::kTasks;
  if (name == "vr") return GraspExperiment::kVr;
  throw UsageError(fmt::format("--experiment: expected bottles, stick, tasks or vr, got '{}'", name));
}

std::string_view ToString(GraspExperiment e) {
  switch (e) {
    case GraspExperiment::kBottles: return "bottles";
    case GraspExperiment::kStick: return "stick";
    case GraspExperiment::kTasks: return "tasks";
    case GraspExperiment::kVr: return "vr";
  }
  return "bottles";
}

fs::path DefaultGraspParamsPath(GraspExperiment e) {
  return ShippedConfigDir() / "synth" / fmt::format("grasp-{}.toml", ToString(e));
}

namespace {

struct RecordingPlan {
  std::string name;
  int subject = 0;
  std::vector<int> scene;  // object indices present (slot -> GraspParams::objects)
  std::vector<PlannedGrasp> grasps;
};

std::vector<int> Shuffled(int n, Rng& rng) {
  std::vector<int> v(static_cast<std::size_t>(n));
  std::iota(v.begin(), v.end(), 0);
  for (int i = n - 1; i > 0; --i) std::swap(v[static_cast<std::size_t>(i)], v[static_cast<std::size_t>(rng.UniformInt(0, i))]);
  return v;
}

// Counts per bin: n items spread as evenly as possible over `bins`, earlier bins first.
std::vector<int> Spread(int n, int bins) {
  std::vector<int> out(static_cast<std::size_t>(bins), n / bins);
  for (int i = 0; i < n % bins; ++i) ++out[static_cast<std::size_t>(i)];
  return out;
}

int ScaledCount(double scale, int total) { return std::max(1, static_cast<int>(std::lround(scale * total))); }

void AddVrGlitches(const GraspParams& p, PlannedGrasp& g, Rng& rng) {
  const double u = rng.Uniform();
  double acc = p.vr_glitch_retry_prob;
  if (u < acc) return void(g.extra_tries = 2);
  acc += p.vr_glitch_jump_prob;
  if (u < acc) return void(g.orientation_jump = true);
  acc += p.vr_glitch_wrong_prob;
  if (u < acc) {
    g.instructed_class = g.class_index;
    const int n = static_cast<int>(p.classes.size());
    g.class_index = (g.class_index + rng.UniformInt(1, n - 1)) % n;
    return;
  }
  acc += p.vr_glitch_reset_prob;
  if (u < acc) g.reset_offset_cm = rng.Uniform(8, 15);
}

std::vector<RecordingPlan> PlanSets(const GraspParams& p, double scale, Rng& rng) {
  const int S = static_cast<int>(p.subjects.size());
  const bool per_object = p.layout == "subject_object";
  const int O = per_object ? static_cast<int>(p.objects.size()) : 1;
  // Recording order: diagonals of the subject x object grid, so the first S recordings
  // cover every subject and every object.
  std::vector<std::pair<int, int>> cells;
  for (int d = 0; d < O; ++d)
    for (int s = 0; s < S; ++s) cells.emplace_back(s, (s + d) % O);
  const int total = S * O * p.repetitions;
  const int sets = ScaledCount(scale, total);
  const int recs = std::min(sets, S * O);
  const std::vector<int> per = Spread(sets, recs);
  std::vector<RecordingPlan> out;
  const int C = static_cast<int>(p.classes.size());
  for (int r = 0; r < recs; ++r) {
    RecordingPlan plan;
    plan.subject = cells[static_cast<std::size_t>(r)].first;
    const int object = cells[static_cast<std::size_t>(r)].second;
    plan.scene = {object};
    plan.name = per_object ? fmt::format("{}_{}", p.subjects[static_cast<std::size_t>(plan.subject)].name,
                                         p.objects[static_cast<std::size_t>(object)].name)
                           : p.subjects[static_cast<std::size_t>(plan.subject)].name;
    for (int k = 0; k < per[static_cast<std::size_t>(r)]; ++k) {
      for (int c : Shuffled(C, rng)) {
        PlannedGrasp g;
        g.class_index = c;
        g.object = 0;
        if (p.experiment == "vr") AddVrGlitches(p, g, rng);
        plan.grasps.push_back(g);
      }
    }
    out.push_back(std::move(plan));
  }
  return out;
}

// Tasks: every subject does the task list in a random order over all objects at once.
std::vector<RecordingPlan> PlanTasks(const GraspParams& p, double scale, Rng& rng) {
  const int S = static_cast<int>(p.subjects.size());
  const int T = static_cast<int>(p.tasks.size());
  const int n = ScaledCount(scale, S * p.tasks_per_recording);
  const int recs = std::min(n, S);
  const std::vector<int> per = Spread(n, recs);
  std::vector<int> scene(p.objects.size());
  std::iota(scene.begin(), scene.end(), 0);
  auto group_of = [&](int c) { return p.classes[static_cast<std::size_t>(c)].Family(); };
  std::set<std::string> groups;
  for (int c = 0; c < static_cast<int>(p.classes.size()); ++c) groups.insert(group_of(c));
  std::vector<RecordingPlan> out;
  std::set<std::string> seen;
  for (int r = 0; r < recs; ++r) {
    RecordingPlan plan;
    plan.subject = r;
    plan.scene = scene;
    plan.name = p.subjects[static_cast<std::size_t>(r)].name;
    enum { kUp, kLying, kDown };
    std::vector<int> state(scene.size(), kUp);
    std::vector<int> order = Shuffled(T, rng);
    auto add_task = [&](int ti) {
      const TaskParams& task = p.tasks[static_cast<std::size_t>(ti)];
      bool first = true;
      for (std::size_t slot = 0; slot < scene.size(); ++slot) {
        if (task.every_other && slot % 2) continue;
        PlannedGrasp g;
        g.object = static_cast<int>(slot);
        g.task = task.name;
        g.task_index = ti;
        g.first_of_task = first;
        first = false;
        std::string transport = task.transport;
        if (transport == "roll" && state[slot] != kLying) transport = "lay_flat";
        if (transport == "lay_flat" && state[slot] == kLying) transport = "roll";
        g.transport = transport;
        // Variants that fit the object's state: lying grasps only on lying bottles, no top
        // grasps on upside-down ones.
        std::vector<int> allowed;
        auto fits = [&](int c) {
          const std::string gr = group_of(c);
          if (state[slot] == kLying) return gr == "lying";
          if (gr == "lying") return false;
          if (state[slot] == kDown && gr == "top") return false;
          return true;
        };
        auto add_allowed = [&](int c) {
          if (fits(c) && std::find(allowed.begin(), allowed.end(), c) == allowed.end()) allowed.push_back(c);
        };
        for (const auto& v : task.variants) {
          if (const int c = p.ClassIndex(v); c >= 0) add_allowed(c);
          for (int c = 0; c < static_cast<int>(p.classes.size()); ++c)
            if (p.classes[static_cast<std::size_t>(c)].group == v) add_allowed(c);
        }
        if (allowed.empty())
          for (int c = 0; c < static_cast<int>(p.classes.size()); ++c) add_allowed(c);
        // Subjects prefer some variants (thesis §6.8.2: 16 of 39 grasps were rare).
        double total = 0;
        for (const int c : allowed) total += p.classes[static_cast<std::size_t>(c)].preference;
        double pick = rng.Uniform() * total;
        g.class_index = allowed.back();
        for (const int c : allowed) {
          pick -= p.classes[static_cast<std::size_t>(c)].preference;
          if (pick < 0) {
            g.class_index = c;
            break;
          }
        }
        seen.insert(group_of(g.class_index));
        if (transport == "lay_flat") state[slot] = kLying;
        if (transport == "upside_down") state[slot] = kDown;
        plan.grasps.push_back(g);
      }
    };
    for (int k = 0; k < per[static_cast<std::size_t>(r)]; ++k) add_task(order[static_cast<std::size_t>(k % T)]);
    // Small scales: append tasks until every grasp group has occurred.
    for (int extra = 0; r == recs - 1 && seen.size() < groups.size() && extra < 4 * T; ++extra)
      add_task(order[static_cast<std::size_t>((per[static_cast<std::size_t>(r)] + extra) % T)]);
    out.push_back(std::move(plan));
  }
  return out;
}

std::string TomlStr(const std::string& s) {
  std::string out = "\"";
  for (char c : s) {
    if (c == '"' || c == '\\') out += '\\';
    out += c;
  }
  return out + "\"";
}
std::string TomlList(const std::vector<std::string>& v) {
  std::string s = "[";
  for (std::size_t i = 0; i < v.size(); ++i) s += (i ? ", " : "") + TomlStr(v[i]);
  return s + "]";
}

std::uintmax_t FileSize(const fs::path& p) {
  std::error_code ec;
  const auto n = fs::file_size(p, ec);
  return ec ? 0 : n;
}

// Leap frame (head-mounted): x right, y up, z toward the user, mm, origin at the head camera.
Eigen::Vector3d ToLeap(const Camera& cam, const Eigen::Vector3d& world_cm) {
  const Eigen::Vector3d c = cam.ToCam(world_cm);
  return Eigen::Vector3d(c.x(), -c.y(), -c.z()) * kMmPerCm;
}
Eigen::Vector3d DirToLeap(const Camera& cam, const Eigen::Vector3d& world_dir) {
  const Eigen::Vector3d c = cam.world_from_cam.transpose() * world_dir;
  return Eigen::Vector3d(c.x(), -c.y(), -c.z()).normalized();
}

struct GazeStreams {
  std::vector<PupilGazeRow> rows;
  std::vector<double> time_s;             // video time
  std::vector<Eigen::Vector2d> true_px;
  std::vector<Eigen::Vector3d> true_point_cm;  // world
  std::vector<Eigen::Vector3d> point_mm;       // written 3-D point (VR: Leap frame)
  std::vector<int> state, trial;
  std::vector<double> confidence;
};

GazeStreams SampleGaze(const GraspParams& p, const Timeline& tl, const HeadTrack& head, const SubjectParams& subject,
                       bool vr, std::int64_t num_frames, Rng& rng) {
  GazeStreams g;
  const double dt = 1.0 / p.gaze_rate_hz;
  const Camera cam0 = head.At(p, 0);
  const double f = cam0.f_px;
  const Eigen::Vector2d cal = subject.calibration_error_deg +
                              Eigen::Vector2d(rng.Normal(0, 0.3 * p.accuracy_deg), rng.Normal(0, 0.3 * p.accuracy_deg));
  Eigen::Vector2d drift = Eigen::Vector2d::Zero();
  std::size_t ev = 0, blink = 0;
  int last_fix = -1;
  const double t0 = rng.Uniform(0, dt);
  for (double t = t0; t < tl.duration_s; t += dt) {
    const double ts = t + rng.Normal(0, 0.0003);
    while (ev + 1 < tl.gaze.size() && tl.gaze[ev].t1 <= ts) ++ev;
    const GazeEvent& e = tl.gaze[ev];
    const Camera cam = head.At(p, ts);
    Eigen::Vector3d w;
    Eigen::Vector2d px;
    bool ok = true;
    if (!e.saccade) {
      w = e.target.World(tl.objects, ts);
      ok = cam.Project(w, &px);
      if (last_fix != static_cast<int>(ev)) drift *= 0.3;  // each fixation re-centres most of the drift
      last_fix = static_cast<int>(ev);
      drift += Eigen::Vector2d(rng.Normal(0, 1), rng.Normal(0, 1)) * (p.drift_deg_per_s * std::sqrt(dt));
    } else {
      const double s = MinJerk((ts - e.t0) / std::max(1e-6, e.t1 - e.t0));
      const Eigen::Vector3d wa = e.from.World(tl.objects, ts), wb = e.target.World(tl.objects, ts);
      Eigen::Vector2d pa, pb;
      ok = cam.Project(wa, &pa) && cam.Project(wb, &pb);
      px = pa + s * (pb - pa);
      w = wa + s * (wb - wa);
    }
    while (blink < tl.blinks.size() && tl.blinks[blink].t1 <= ts) ++blink;
    const bool in_blink = blink < tl.blinks.size() && ts >= tl.blinks[blink].t0;
    Eigen::Vector2d noise_deg = cal + drift + Eigen::Vector2d(rng.Normal(0, p.precision_deg), rng.Normal(0, p.precision_deg));
    double conf = rng.Uniform(0.86, 1.0);
    int state = e.saccade ? 1 : 0;
    if (in_blink) {
      conf = rng.Uniform(0.0, 0.08);
      noise_deg += Eigen::Vector2d(rng.Normal(0, 3), 6 + rng.Normal(0, 3));  // the pupil detector slides down the lid
      state = 2;
    } else if (rng.Bernoulli(p.low_confidence_prob)) {
      conf = rng.Uniform(0.2, 0.55);
      noise_deg += Eigen::Vector2d(rng.Normal(0, 2), rng.Normal(0, 2));
    }
    if (!ok) {
      conf = 0;
      px = Eigen::Vector2d(cam.cx, cam.cy);
      state = 3;
    }
    const Eigen::Vector2d noisy = px + f * Eigen::Vector2d(std::tan(noise_deg.x() * kRadPerDeg), std::tan(noise_deg.y() * kRadPerDeg));
    // 3-D point: the noisy direction at the true depth.
    Eigen::Vector3d c = cam.ToCam(w);
    const double depth = std::max(5.0, c.z());
    const Eigen::Vector3d ray((noisy.x() - cam.cx) / f, (noisy.y() - cam.cy) / f, 1.0);
    const Eigen::Vector3d point_cam_cm = ray * depth;
    PupilGazeRow row;
    row.time_s = ts;
    row.world_index = std::clamp<std::int64_t>(std::llround(ts * p.video_fps), 0, std::max<std::int64_t>(0, num_frames - 1));
    row.confidence = std::round(conf * 1e6) / 1e6;
    row.position_norm = Eigen::Vector2d(noisy.x() / cam.width, noisy.y() / cam.height);
    row.point_3d_mm = point_cam_cm * kMmPerCm;
    row.eye_center0_mm = Eigen::Vector3d(20, 15, -20);
    row.eye_center1_mm = Eigen::Vector3d(-40, 15, -20);
    row.normal0 = (row.point_3d_mm - row.eye_center0_mm).normalized();
    row.normal1 = (row.point_3d_mm - row.eye_center1_mm).normalized();
    if (vr) {
      const Eigen::Vector3d world_noisy = cam.position_cm + cam.world_from_cam * point_cam_cm;
      g.point_mm.push_back(ToLeap(cam, world_noisy));
    }
    g.rows.push_back(row);
    g.time_s.push_back(ts);
    g.true_px.push_back(px);
    g.true_point_cm.push_back(w);
    g.state.push_back(state);
    g.trial.push_back(e.trial);
    g.confidence.push_back(row.confidence);
  }
  return g;
}

struct Context {
  const GraspParams& p;
  const kinematics::HandModel& model;
  const GraspOptions& options;
  const Provenance& provenance;
  fs::path out;
  std::vector<std::string> annotated;  // annotated class names
};

// The annotated frame of an event, as a labeller marks it: the first frame at or after it.
std::int64_t FrameAtOrAfter(double t_s, double fps, std::int64_t num_frames) {
  return std::clamp<std::int64_t>(static_cast<std::int64_t>(std::ceil(t_s * fps - 1e-9)), 0, num_frames - 1);
}

// Per-frame truth and device streams of one recording, in frame order.
struct FrameStreams {
  std::vector<double> time_s;                  // video time
  std::vector<double> hand_pose;               // frames x dofs
  std::vector<std::uint8_t> hand_mask_bits;    // frames x height x ceil(width / 8); not VR
  std::vector<std::int32_t> hand_pixels;       // not VR
  std::vector<double> camera_position_cm;      // frames x 3
  std::vector<double> camera_yaw_pitch_rad;    // frames x 2
  std::vector<double> object_position_cm;      // frames x objects x 3
  std::vector<std::uint8_t> object_visible;    // frames x objects
  std::vector<io::ObjectBox> boxes;            // not VR
  std::vector<LeapWriteFrame> leap;            // VR
  std::vector<std::string> object_rows;        // VR: the rows of objects.csv
};

// Everything one recording's simulation produced; the writers only format it.
struct SimulatedRecording {
  BuiltTimeline built;  // its trials carry their annotated class
  HeadTrack head;
  GazeStreams gaze;
  std::int64_t num_frames = 0;
  double clock0_s = 0;        // gaze/Leap clock at video time 0
  double system_start_s = 0;  // not VR: Pupil's system-clock start of the recording
  bool rendered = false;      // the video was rendered (frames went to the sink)
  FrameStreams frames;
  std::vector<AnnotationRow> annotations;
  std::vector<std::string> annotation_extra_columns;
  std::vector<std::int64_t> class_frames;  // [0] idle, then per annotated class
};

// Called with each rendered, noisy video frame (BGR), in order.
using VideoSink = std::function<void(const cv::Mat& bgr)>;

// The per-pixel sensor noise a rendered frame gets: a few fixed patterns, one drawn per frame.
std::vector<cv::Mat> SensorNoiseBank(const GraspParams& p, Rng& frame_rng) {
  const int width_px = p.frame_width_px, height_px = p.frame_height_px;
  std::vector<cv::Mat> bank;
  for (int k = 0; k < 6; ++k) {
    cv::Mat noise(height_px, width_px, CV_16SC3);
    for (int y = 0; y < height_px; ++y) {
      auto* row = noise.ptr<std::int16_t>(y);
      for (int x = 0; x < 3 * width_px; ++x) row[x] = static_cast<std::int16_t>(std::lround(frame_rng.Normal(0, p.sensor_noise)));
    }
    bank.push_back(noise);
  }
  return bank;
}

// A detector's box around an object's silhouette: jittered, kept inside the image.
io::ObjectBox JitteredBox(const GraspParams& p, const Box2& silhouette, std::int64_t frame, const std::string& object,
                          Rng& frame_rng) {
  const int width_px = p.frame_width_px, height_px = p.frame_height_px;
  io::ObjectBox box;
  box.frame = frame;
  const double jitter_px = p.box_jitter_px;
  box.x_px = std::clamp(silhouette.x + frame_rng.Normal(0, jitter_px), 0.0, width_px - 2.0);
  box.y_px = std::clamp(silhouette.y + frame_rng.Normal(0, jitter_px), 0.0, height_px - 2.0);
  box.w_px = std::clamp(silhouette.w + frame_rng.Normal(0, jitter_px), 1.0, width_px - box.x_px);
  box.h_px = std::clamp(silhouette.h + frame_rng.Normal(0, jitter_px), 1.0, height_px - box.y_px);
  box.object = object;
  return box;
}

// The hand as the Leap reports it at time `t_s`, or nullopt when it is not tracked: it sees the
// hand within its cone below the headset; frames outside it or random dropouts carry no hand.
std::optional<LeapWriteHand> TrackedLeapHand(const Context& ctx, const Camera& cam, const kinematics::HandModelData& data,
                                             const std::vector<TrackingJump>& jumps, double t_s, Rng& frame_rng) {
  const Eigen::Vector3d wrist_leap = ToLeap(cam, data.joint_world[0].translation());
  const bool in_cone = wrist_leap.z() < -50 && std::abs(wrist_leap.x()) < -1.2 * wrist_leap.z() &&
                       std::abs(wrist_leap.y()) < -1.2 * wrist_leap.z();
  if (!in_cone || frame_rng.Bernoulli(ctx.p.vr_dropout_prob)) return std::nullopt;
  Eigen::Matrix3d rot = data.joint_world[0].linear();
  for (const TrackingJump& j : jumps)
    if (t_s >= j.t0 && t_s < j.t1) rot = rot * Eigen::AngleAxisd(j.angle_deg * kRadPerDeg, Eigen::Vector3d::UnitX()).toRotationMatrix();
  LeapWriteHand hand;
  const Eigen::Vector3d wrist = data.joint_world[0].translation();
  const Eigen::Vector3d dir = rot.col(0);
  const int middle = ctx.model.JointIndex("middle_mcp");
  const double palm_offset = 0.5 * (data.joint_world[static_cast<std::size_t>(middle)].translation() - wrist).dot(data.joint_world[0].linear().col(0));
  hand.palm_mm = ToLeap(cam, wrist + palm_offset * dir);
  hand.direction = DirToLeap(cam, dir);
  hand.palm_normal = DirToLeap(cam, -rot.col(2));
  const char* names[5][3] = {{"thumb_cmc", "thumb_mcp", "thumb_ip"}, {"index_mcp", "index_pip", "index_dip"},
                             {"middle_mcp", "middle_pip", "middle_dip"}, {"ring_mcp", "ring_pip", "ring_dip"},
                             {"little_mcp", "little_pip", "little_dip"}};
  const Eigen::Matrix3d jump = rot * data.joint_world[0].linear().transpose();  // applied about the wrist
  auto jumped_to_leap = [&](const Eigen::Vector3d& w) { return ToLeap(cam, wrist + jump * (w - wrist)); };
  auto joint = [&](const char* name) -> Eigen::Vector3d { return data.joint_world[static_cast<std::size_t>(ctx.model.JointIndex(name))].translation(); };
  for (int fi = 0; fi < 5; ++fi) {
    LeapWriteFinger finger;
    finger.type = static_cast<io::FingerType>(fi);
    finger.mcp_mm = jumped_to_leap(joint(names[fi][0]));
    finger.pip_mm = jumped_to_leap(joint(names[fi][1]));
    finger.dip_mm = jumped_to_leap(joint(names[fi][2]));
    finger.tip_mm = jumped_to_leap(data.fingertip_world.row(fi).transpose());
    finger.direction = (finger.tip_mm - finger.dip_mm).normalized();
    hand.fingers.push_back(finger);
  }
  return hand;
}

// Packs a 0/1 mask into `bits` (numpy unpackbits order); returns the number of set pixels.
std::int32_t PackMaskBits(const cv::Mat& mask, int width_px, int height_px, std::uint8_t* bits) {
  const int row_bytes = (width_px + 7) / 8;
  std::int32_t count = 0;
  for (int y = 0; y < height_px; ++y) {
    const std::uint8_t* row = mask.ptr<std::uint8_t>(y);
    for (int x = 0; x < width_px; ++x)
      if (row[x]) {
        bits[y * row_bytes + x / 8] |= static_cast<std::uint8_t>(0x80 >> (x % 8));
        ++count;
      }
  }
  return count;
}

// Steps the recording frame by frame: hand pose, head camera, objects, and the device output of
// each frame (not VR: the rendered frame, the hand mask, object boxes; VR: the Leap frame and
// object positions). `video`, when set, receives each rendered frame.
FrameStreams SimulateFrames(const Context& ctx, const RecordingPlan& plan, const SimulatedRecording& sim,
                            const VideoSink& video, Rng& frame_rng, Progress* progress) {
  const GraspParams& p = ctx.p;
  const bool vr = p.experiment == "vr";
  const Timeline& timeline = sim.built.timeline;
  const double fps = p.video_fps;
  const std::int64_t num_frames = sim.num_frames;
  const double clock0_s = sim.clock0_s;
  const int width_px = p.frame_width_px, height_px = p.frame_height_px, mask_row_bytes = (width_px + 7) / 8;
  const std::size_t num_objects = plan.scene.size();
  const SubjectParams& subject = p.subjects[static_cast<std::size_t>(plan.subject)];

  FrameStreams frames;
  frames.time_s.resize(static_cast<std::size_t>(num_frames));
  kinematics::HandModelData data(ctx.model);
  std::vector<cv::Mat> noise_bank;
  if (video) noise_bank = SensorNoiseBank(p, frame_rng);
  const std::size_t mask_bytes = static_cast<std::size_t>(height_px * mask_row_bytes);
  if (!vr) frames.hand_mask_bits.resize(static_cast<std::size_t>(num_frames) * mask_bytes);
  cv::Mat bgr, mask, work;
  for (std::int64_t k = 0; k < num_frames; ++k) {
    const double t = static_cast<double>(k) / fps;
    frames.time_s[static_cast<std::size_t>(k)] = t;
    const Camera cam = sim.head.At(p, t);
    const kinematics::Pose q = timeline.hand.At(t, ctx.model, timeline.objects);
    kinematics::ForwardKinematics(ctx.model, q, &data);
    frames.hand_pose.insert(frames.hand_pose.end(), q.data(), q.data() + q.size());
    frames.camera_position_cm.insert(frames.camera_position_cm.end(), {cam.position_cm.x(), cam.position_cm.y(), cam.position_cm.z()});
    const Eigen::Vector2d yp = YawPitch(cam.position_cm, cam.position_cm + cam.world_from_cam.col(2));
    frames.camera_yaw_pitch_rad.insert(frames.camera_yaw_pitch_rad.end(), {yp.x(), yp.y()});
    RenderScene scene;
    scene.params = &p;
    scene.camera = &cam;
    scene.model = &ctx.model;
    scene.hand = &data;
    scene.skin_rgb = subject.skin_rgb;
    for (std::size_t slot = 0; slot < num_objects; ++slot) {
      const Eigen::Isometry3d pose = timeline.objects[slot].At(t);
      const bool visible = timeline.objects[slot].Visible(t);
      frames.object_position_cm.insert(frames.object_position_cm.end(), {pose.translation().x(), pose.translation().y(), pose.translation().z()});
      frames.object_visible.push_back(visible ? 1 : 0);
      const ObjectParams& o = p.objects[static_cast<std::size_t>(plan.scene[slot])];
      if (visible) scene.objects.emplace_back(&o, pose);
      if (vr) {
        const Eigen::Vector3d c = ToLeap(cam, pose * AnchorPoint(o, "body"));
        frames.object_rows.push_back(fmt::format("{},{:.6f},{},{:.2f},{:.2f},{:.2f},{}", k, clock0_s + t, o.name, c.x(), c.y(), c.z(), visible ? 1 : 0));
      } else if (visible && !frame_rng.Bernoulli(p.box_dropout_prob)) {
        if (auto silhouette = ObjectBoxPx(cam, o, pose)) frames.boxes.push_back(JitteredBox(p, *silhouette, k, o.name, frame_rng));
      }
    }
    if (vr) {
      LeapWriteFrame leap_frame;
      leap_frame.id = k + 1;
      leap_frame.time_s = clock0_s + t;
      leap_frame.hand = TrackedLeapHand(ctx, cam, data, sim.built.jumps, t, frame_rng);
      frames.leap.push_back(leap_frame);
    } else {
      Render(scene, &bgr, &mask);
      if (video) {
        bgr.convertTo(work, CV_16SC3);
        work += noise_bank[static_cast<std::size_t>(frame_rng.UniformInt(0, static_cast<int>(noise_bank.size()) - 1))];
        work.convertTo(bgr, CV_8UC3);
        video(bgr);
      }
      std::uint8_t* bits = frames.hand_mask_bits.data() + static_cast<std::size_t>(k) * mask_bytes;
      frames.hand_pixels.push_back(PackMaskBits(mask, width_px, height_px, bits));
    }
    if (progress && (k % 64) == 0) {
      progress->Advance(64);
      ThrowIfInterrupted();
    }
  }
  return frames;
}

// The labeller's annotations: one row per trial and the annotated class of every frame. Sets each
// trial's annotated class and collects the gaze leads of the trials that count.
void Annotate(const Context& ctx, const RecordingPlan& plan, SimulatedRecording* sim, std::vector<double>* leads) {
  const GraspParams& p = ctx.p;
  const bool vr = p.experiment == "vr";
  const bool tasks = p.experiment == "tasks";
  const double fps = p.video_fps;
  sim->class_frames.assign(ctx.annotated.size() + 1, 0);
  std::vector<std::int64_t> labelled(static_cast<std::size_t>(sim->num_frames), 0);
  sim->annotation_extra_columns = {"index", "object"};
  if (tasks) sim->annotation_extra_columns.push_back("task");
  if (vr) sim->annotation_extra_columns.push_back("reject");
  for (Trial& tr : sim->built.timeline.trials) {
    const ClassParams& c = p.classes[static_cast<std::size_t>(tr.class_index)];
    tr.annotated_class = static_cast<int>(std::find(ctx.annotated.begin(), ctx.annotated.end(), c.name) - ctx.annotated.begin()) + 1;
    AnnotationRow row;
    row.trial = plan.name;
    row.grasp = c.name;
    row.begin_frame = FrameAtOrAfter(tr.begin_s, fps, sim->num_frames);
    row.touch_frame = FrameAtOrAfter(tr.touch_s, fps, sim->num_frames);
    row.end_frame = FrameAtOrAfter(tr.end_s, fps, sim->num_frames);
    row.extra = {std::to_string(tr.index + 1), p.objects[static_cast<std::size_t>(plan.scene[static_cast<std::size_t>(tr.object)])].name};
    if (tasks) row.extra.push_back(tr.task);
    if (vr) row.extra.push_back(tr.reject);
    for (std::int64_t k = row.begin_frame; k <= row.end_frame; ++k) labelled[static_cast<std::size_t>(k)] = tr.annotated_class;
    sim->annotations.push_back(row);
    if (tr.gaze_on_grasp && std::isfinite(tr.lead_s) && tr.reject.empty()) leads->push_back(tr.lead_s);
  }
  for (std::int64_t v : labelled) ++sim->class_frames[static_cast<std::size_t>(v)];
}

// Simulates one recording: timeline, head, gaze, the frames and the annotations. Each stream
// draws from its own generator derived from the seed and the recording's index.
SimulatedRecording SimulateRecording(const Context& ctx, const RecordingPlan& plan, int rec_index, const VideoSink& video,
                                     Progress* progress, std::vector<double>* leads) {
  const GraspParams& p = ctx.p;
  const bool vr = p.experiment == "vr";
  auto stream_rng = [&](std::uint64_t stream) {
    return Rng::Derive(ctx.options.seed, static_cast<std::uint64_t>(rec_index) * 7919 + stream);
  };
  Rng timeline_rng = stream_rng(17);
  const SubjectParams& subject = p.subjects[static_cast<std::size_t>(plan.subject)];
  SimulatedRecording sim;
  sim.built = BuildTimeline(p, ctx.model, plan.subject, plan.grasps, plan.scene, timeline_rng);
  Rng head_rng = stream_rng(18);
  sim.head = BuildHead(p, sim.built.timeline, head_rng);
  sim.num_frames = static_cast<std::int64_t>(std::floor(sim.built.timeline.duration_s * p.video_fps));
  Rng gaze_rng = stream_rng(19);
  sim.gaze = SampleGaze(p, sim.built.timeline, sim.head, subject, vr, sim.num_frames, gaze_rng);
  Rng frame_rng = stream_rng(20);
  // Pupil clock: an arbitrary epoch, as Pupil Capture's monotonic clock has.
  sim.clock0_s = 1000.0 + std::floor(frame_rng.Uniform(0, 50000.0));
  sim.rendered = static_cast<bool>(video);
  sim.frames = SimulateFrames(ctx, plan, sim, video, frame_rng, progress);
  Annotate(ctx, plan, &sim, leads);
  if (!vr) sim.system_start_s = 1.5e9 + std::floor(frame_rng.Uniform(0, 1e8));
  return sim;
}

// The top of recording.toml, common to both recording formats.
std::string DescriptorHeader(const Context& ctx, const RecordingPlan& plan, const GraspRecordingSummary& sum) {
  const GraspParams& p = ctx.p;
  const bool vr = p.experiment == "vr";
  const std::string& subject = p.subjects[static_cast<std::size_t>(plan.subject)].name;
  std::string toml = fmt::format(
      "# Recording descriptor (docs/grasp-recordings.md). Paths are relative to this file.\n"
      "format = {}\nversion = 1\nexperiment = {}\ntrial = {}\nsubject = {}\n"
      "object = \"\"            # the annotations' object column names each grasp's target\n"
      "classes = {}   # annotated grasp classes, id = index + 1 (0 = idle)\n",
      TomlStr(vr ? kVrGraspRecordingFormat : kGraspRecordingFormat), TomlStr(p.experiment), TomlStr(plan.name),
      TomlStr(subject), TomlList(ctx.annotated));
  std::string notes = fmt::format("simulated by handpose-synth grasp; objects: {}; right hand", fmt::join(sum.objects, ", "));
  toml += fmt::format("notes = {}\n", TomlStr(notes));
  return toml;
}

// VR devices: Leap playback JSON, 3-D gaze and object positions. Returns the descriptor's part.
std::string WriteVrDeviceFiles(const Context& ctx, const RecordingPlan& plan, const SimulatedRecording& sim,
                               const fs::path& dir, GraspRecordingSummary* sum) {
  const GraspParams& p = ctx.p;
  WriteLeapPlayback(dir / "leap.json", plan.name, sim.frames.leap);
  std::string gaze_csv = "time_s,x_mm,y_mm,z_mm,confidence,x_norm,y_norm,valid\n";
  for (std::size_t i = 0; i < sim.gaze.rows.size(); ++i) {
    const auto& r = sim.gaze.rows[i];
    const Eigen::Vector3d& point_mm = sim.gaze.point_mm[i];
    gaze_csv += fmt::format("{:.6f},{:.2f},{:.2f},{:.2f},{},{:.6f},{:.6f},{}\n", sim.clock0_s + r.time_s, point_mm.x(),
                            point_mm.y(), point_mm.z(), r.confidence, r.position_norm.x(), r.position_norm.y(),
                            r.confidence >= 0.6 ? 1 : 0);
  }
  WriteFileAtomic(dir / "gaze.csv", gaze_csv);
  std::string objects_csv = "frame,time_s,object,x_mm,y_mm,z_mm,visible\n";
  for (const auto& r : sim.frames.object_rows) objects_csv += r + "\n";
  WriteFileAtomic(dir / "objects.csv", objects_csv);
  sum->files.insert(sum->files.end(), {dir / "leap.json", dir / "gaze.csv", dir / "objects.csv"});
  return fmt::format(
      "frame_rate_hz = {}\n"
      "tracking_frame = \"head-mounted Leap: origin at the headset, x right, y up, z toward the user, mm\"\n"
      "\n[leap]                 # leapjs-playback JSON, io::ReadLeapRecording\nfile = \"leap.json\"\n"
      "\n[gaze3d]               # time_s (Leap clock), x_mm, y_mm, z_mm (tracking frame), confidence\n"
      "file = \"gaze.csv\"\nrate_hz = {}\n"
      "\n[objects]              # per Leap frame: object centre in the tracking frame\nfile = \"objects.csv\"\n"
      "\n[annotations]          # Leap frame indices (0-based)\nfile = \"annotations.csv\"\n",
      p.video_fps, p.gaze_rate_hz);
}

// Pupil Labs devices (the video is written while simulating): gaze export, recording info, frame
// timestamps and object boxes. Returns the descriptor's part.
std::string WritePupilDeviceFiles(const Context& ctx, const RecordingPlan& plan, const SimulatedRecording& sim,
                                  const fs::path& dir, GraspRecordingSummary* sum) {
  const GraspParams& p = ctx.p;
  WritePupilGazeCsv(dir / "exports" / "000" / "gaze_positions.csv", [&] {
    std::vector<PupilGazeRow> rows = sim.gaze.rows;
    for (auto& row : rows) row.time_s += sim.clock0_s;
    return rows;
  }());
  io::PupilRecordingInfo info;
  info.start_time_synced_s = sim.clock0_s;
  info.start_time_system_s = sim.system_start_s;
  info.duration_s = sim.built.timeline.duration_s;
  info.software_version = "1.16.95";
  info.recording_uuid = fmt::format("synth-{}-{}", p.experiment, plan.name);
  WritePupilInfo(dir / "info.player.json", info);
  std::vector<double> world_ts(sim.frames.time_s.size());
  for (std::size_t k = 0; k < world_ts.size(); ++k) world_ts[k] = sim.clock0_s + sim.frames.time_s[k];
  WriteNpyF8(dir / "world_timestamps.npy", world_ts);
  WriteObjectBoxesCsv(dir / "boxes.csv", sim.frames.boxes);
  sum->files.insert(sum->files.end(), {dir / "exports" / "000" / "gaze_positions.csv", dir / "info.player.json",
                                       dir / "world_timestamps.npy", dir / "boxes.csv"});
  if (sim.rendered) sum->files.push_back(dir / "world.avi");
  const int width_px = p.frame_width_px, height_px = p.frame_height_px;
  return fmt::format(
      "camera_hfov_deg = {}\nframe_width_px = {}\nframe_height_px = {}\n"
      "\n[video]\nfile = {}\ntimestamps = \"world_timestamps.npy\"   # frame times in the gaze clock (s)\n"
      "fps = {}\ncodec = \"MJPG\"\nwidth_px = {}\nheight_px = {}\n"
      "\n[gaze]                 # Pupil Player export (io::ReadPupilGazeCsv)\nfile = \"exports/000/gaze_positions.csv\"\n"
      "format = \"pupil\"\nrate_hz = {}\n"
      "\n[annotations]          # video frame indices (0-based)\nfile = \"annotations.csv\"\n"
      "\n[boxes]                # per-frame object boxes (px, upper-left corner)\nfile = \"boxes.csv\"\n",
      p.camera_hfov_deg, width_px, height_px, sim.rendered ? "\"world.avi\"" : "\"\"   # not rendered (--no-video)",
      p.video_fps, width_px, height_px, p.gaze_rate_hz);
}

// Annotations, the device files and recording.toml: what a recorded session would hold.
void WriteDeviceFiles(const Context& ctx, const RecordingPlan& plan, const SimulatedRecording& sim, const fs::path& dir,
                      GraspRecordingSummary* sum) {
  WriteGraspAnnotationsCsv(dir / "annotations.csv", sim.annotations, sim.annotation_extra_columns);
  sum->files.push_back(dir / "annotations.csv");
  std::string toml = DescriptorHeader(ctx, plan, *sum);
  toml += ctx.p.experiment == "vr" ? WriteVrDeviceFiles(ctx, plan, sim, dir, sum) : WritePupilDeviceFiles(ctx, plan, sim, dir, sum);
  WriteFileAtomic(dir / "recording.toml", toml);
  sum->files.push_back(dir / "recording.toml");
}

void WriteTruthFrames(const Context& ctx, const RecordingPlan& plan, const SimulatedRecording& sim, io::H5Writer& w) {
  const GraspParams& p = ctx.p;
  const FrameStreams& frames = sim.frames;
  const auto n = static_cast<hsize_t>(sim.num_frames);
  const auto dofs = static_cast<hsize_t>(ctx.model.num_dofs());
  const auto num_objects = static_cast<hsize_t>(plan.scene.size());
  w.WriteVector("frames/time_s", frames.time_s, "s");
  w.WriteArray<double>("frames/hand_pose", frames.hand_pose.data(), {n, dofs}, "rad|cm");
  w.WriteStrings("frames/dof_names", ctx.model.dof_names());
  w.WriteArray<double>("frames/camera_position", frames.camera_position_cm.data(), {n, 3}, "cm");
  w.WriteArray<double>("frames/camera_yaw_pitch", frames.camera_yaw_pitch_rad.data(), {n, 2}, "rad");
  w.WriteArray<double>("frames/object_position", frames.object_position_cm.data(), {n, num_objects, 3}, "cm");
  w.WriteArray<std::uint8_t>("frames/object_visible", frames.object_visible.data(), {n, num_objects});
  if (p.experiment != "vr") {
    const int width_px = p.frame_width_px, height_px = p.frame_height_px, mask_row_bytes = (width_px + 7) / 8;
    w.WriteArray<std::uint8_t>("frames/hand_mask_bits", frames.hand_mask_bits.data(),
                               {n, static_cast<hsize_t>(height_px), static_cast<hsize_t>(mask_row_bytes)});
    w.SetAttr("frames/hand_mask_bits", "layout", "numpy.unpackbits(m, axis=-1)[..., :width] gives the 0/1 mask");
    w.SetAttr("frames/hand_mask_bits", "width", static_cast<std::int64_t>(width_px));
    w.WriteVector("frames/hand_pixels", frames.hand_pixels);
  }
}

void WriteTruthTrials(const Context& ctx, const RecordingPlan& plan, const SimulatedRecording& sim, io::H5Writer& w) {
  const GraspParams& p = ctx.p;
  const std::vector<Trial>& trials = sim.built.timeline.trials;
  const auto num_trials = trials.size();
  std::vector<double> begin(num_trials), touch(num_trials), release(num_trials), end(num_trials), onset(num_trials), lead(num_trials);
  std::vector<std::int32_t> performed(num_trials), annotated(num_trials), object(num_trials), on_grasp(num_trials),
      touch_frame(num_trials);
  std::vector<std::string> region(num_trials), reject(num_trials), performed_name(num_trials);
  std::vector<double> gaze_point(3 * num_trials);
  for (std::size_t i = 0; i < num_trials; ++i) {
    const Trial& tr = trials[i];
    begin[i] = tr.begin_s;
    touch[i] = tr.touch_s;
    release[i] = tr.release_s;
    end[i] = tr.end_s;
    onset[i] = tr.fixation_onset_s;
    lead[i] = tr.lead_s;
    performed[i] = plan.grasps[i].class_index;
    performed_name[i] = p.classes[static_cast<std::size_t>(plan.grasps[i].class_index)].name;
    annotated[i] = tr.annotated_class;
    object[i] = tr.object;
    on_grasp[i] = tr.gaze_on_grasp ? 1 : 0;
    touch_frame[i] = static_cast<std::int32_t>(FrameAtOrAfter(tr.touch_s, p.video_fps, sim.num_frames));
    region[i] = tr.gaze_region;
    reject[i] = tr.reject;
    for (int c = 0; c < 3; ++c) gaze_point[3 * i + static_cast<std::size_t>(c)] = tr.gaze_point_cm[c];
  }
  w.WriteVector("trials/begin_s", begin, "s");
  w.WriteVector("trials/touch_s", touch, "s");
  w.WriteVector("trials/release_s", release, "s");
  w.WriteVector("trials/end_s", end, "s");
  w.WriteVector("trials/fixation_onset_s", onset, "s");
  w.WriteVector("trials/gaze_lead_s", lead, "s");
  w.WriteVector("trials/touch_frame", touch_frame);
  w.WriteVector("trials/performed_class", performed);
  w.WriteStrings("trials/performed_name", performed_name);
  w.WriteVector("trials/annotated_class", annotated);
  w.WriteVector("trials/object_slot", object);
  w.WriteVector("trials/gaze_on_grasp", on_grasp);
  w.WriteStrings("trials/gaze_region", region);
  w.WriteStrings("trials/reject", reject);
  w.WriteArray<double>("trials/gaze_point_object_cm", gaze_point.data(), {num_trials, 3}, "cm");
}

void WriteTruthGaze(const SimulatedRecording& sim, io::H5Writer& w) {
  const GazeStreams& gaze = sim.gaze;
  const auto num_samples = static_cast<hsize_t>(gaze.rows.size());
  std::vector<double> true_px(2 * num_samples), true_point_cm(3 * num_samples);
  for (std::size_t i = 0; i < gaze.time_s.size(); ++i) {
    true_px[2 * i] = gaze.true_px[i].x();
    true_px[2 * i + 1] = gaze.true_px[i].y();
    for (int c = 0; c < 3; ++c) true_point_cm[3 * i + static_cast<std::size_t>(c)] = gaze.true_point_cm[i][c];
  }
  w.WriteVector("gaze/time_s", gaze.time_s, "s");
  w.WriteArray<double>("gaze/true_px", true_px.data(), {num_samples, 2}, "px");
  w.WriteArray<double>("gaze/true_point_world_cm", true_point_cm.data(), {num_samples, 3}, "cm");
  w.WriteVector("gaze/state", gaze.state);
  w.SetAttr("gaze/state", "values", "0 fixation, 1 saccade, 2 blink, 3 target behind the camera");
  w.WriteVector("gaze/trial", gaze.trial);
}

// The simulator's ground truth, apart from the recording: never an input of the methods under test.
fs::path WriteTruth(const Context& ctx, const RecordingPlan& plan, const SimulatedRecording& sim) {
  const GraspParams& p = ctx.p;
  const fs::path truth = ctx.out / "truth" / (plan.name + ".h5");
  fs::create_directories(truth.parent_path());
  io::H5Writer w(truth, kGraspTruthFormat, kGraspTruthFormatVersion);
  w.WriteProvenance(ctx.provenance);
  w.SetAttr("/", "experiment", p.experiment);
  w.SetAttr("/", "recording", plan.name);
  w.SetAttr("/", "video_fps", p.video_fps);
  w.SetAttr("/", "gaze_clock_offset_s", sim.clock0_s);  // gaze/Leap clock = video time + this
  w.SetAttr("/", "focal_px", sim.head.At(p, 0).f_px);
  WriteTruthFrames(ctx, plan, sim, w);
  WriteTruthTrials(ctx, plan, sim, w);
  // The simulator's own class families (tasks: the groups co-clustering should find).
  std::vector<std::string> class_names, class_groups;
  for (const auto& c : p.classes) class_names.push_back(c.name), class_groups.push_back(c.Family());
  w.WriteStrings("classes/name", class_names);
  w.WriteStrings("classes/group", class_groups);
  WriteTruthGaze(sim, w);
  std::vector<double> blink_start_s, blink_end_s;
  for (const Blink& b : sim.built.timeline.blinks) blink_start_s.push_back(b.t0), blink_end_s.push_back(b.t1);
  w.WriteVector("blinks/start_s", blink_start_s, "s");
  w.WriteVector("blinks/end_s", blink_end_s, "s");
  std::vector<double> jump_start_s, jump_end_s, jump_angle_deg;
  for (const TrackingJump& j : sim.built.jumps)
    jump_start_s.push_back(j.t0), jump_end_s.push_back(j.t1), jump_angle_deg.push_back(j.angle_deg);
  w.WriteVector("tracking_jumps/start_s", jump_start_s, "s");
  w.WriteVector("tracking_jumps/end_s", jump_end_s, "s");
  w.WriteVector("tracking_jumps/angle_deg", jump_angle_deg, "deg");
  w.Commit();
  return truth;
}

// One recording: simulate it (streaming the rendered video to world.avi), then write the device
// files and the truth.
GraspRecordingSummary WriteRecording(const Context& ctx, const RecordingPlan& plan, int rec_index, Progress* progress,
                                     std::vector<double>* leads) {
  const GraspParams& p = ctx.p;
  const fs::path dir = ctx.out / plan.name;
  fs::create_directories(dir);
  std::unique_ptr<MjpgWriter> video;
  VideoSink video_sink;
  if (p.experiment != "vr" && ctx.options.video && p.render_video) {
    video = std::make_unique<MjpgWriter>(dir / "world.avi", p.video_fps, p.frame_width_px, p.frame_height_px, p.video_quality);
    video_sink = [&video](const cv::Mat& bgr) { video->WriteBgr(bgr.data); };
  }
  const SimulatedRecording sim = SimulateRecording(ctx, plan, rec_index, video_sink, progress, leads);
  if (video) video->Close();

  GraspRecordingSummary sum;
  sum.name = plan.name;
  sum.subject = p.subjects[static_cast<std::size_t>(plan.subject)].name;
  for (int o : plan.scene) sum.objects.push_back(p.objects[static_cast<std::size_t>(o)].name);
  sum.frames = sim.num_frames;
  sum.gaze_samples = static_cast<std::int64_t>(sim.gaze.rows.size());
  sum.trials = static_cast<int>(sim.built.timeline.trials.size());
  sum.class_frames = sim.class_frames;
  WriteDeviceFiles(ctx, plan, sim, dir, &sum);
  sum.files.push_back(WriteTruth(ctx, plan, sim));
  for (const auto& f : sum.files) sum.bytes += FileSize(f);
  return sum;
}

}  // namespace

GraspResult SimulateGrasp(const GraspOptions& options, const fs::path& out_dir, const Provenance& provenance) {
  const auto start = std::chrono::steady_clock::now();
  if (!(options.scale > 0 && options.scale <= 4)) throw UsageError(fmt::format("--scale: expected (0, 4], got {}", options.scale));
  const fs::path params_path = options.params.empty() ? DefaultGraspParamsPath(options.experiment) : options.params;
  GraspParams p = LoadGraspParams(params_path);
  if (p.experiment != ToString(options.experiment)) {
    throw ConfigError(fmt::format("{}: experiment: expected '{}' (the --experiment), got '{}'", params_path.string(),
                                  ToString(options.experiment), p.experiment));
  }
  if (options.frame_width_px > 0) p.frame_width_px = options.frame_width_px;
  if (options.frame_height_px > 0) p.frame_height_px = options.frame_height_px;
  if (p.frame_width_px < 16 || p.frame_height_px < 16) throw UsageError("--width/--height: expected at least 16 px");
  const fs::path hand_path = options.hand_model.empty() ? ShippedConfigDir() / "hand" / "default-48dof.toml" : options.hand_model;
  const kinematics::HandModel model = kinematics::HandModel::FromToml(hand_path);

  Rng plan_rng = Rng::Derive(options.seed, 1);
  const std::vector<RecordingPlan> plans = p.experiment == "tasks" ? PlanTasks(p, options.scale, plan_rng)
                                                                   : PlanSets(p, options.scale, plan_rng);
  std::error_code ec;
  fs::create_directories(out_dir, ec);
  if (ec) throw IoError(fmt::format("{}: cannot create the output folder: {}", out_dir.string(), ec.message()));

  Context ctx{p, model, options, provenance, out_dir, p.AnnotatedClasses()};
  GraspResult result;
  result.experiment = p.experiment;
  result.class_names = {"idle"};
  result.class_names.insert(result.class_names.end(), ctx.annotated.begin(), ctx.annotated.end());
  result.class_frames.assign(result.class_names.size(), 0);
  std::size_t planned_grasps = 0;
  for (const auto& pl : plans) planned_grasps += pl.grasps.size();
  // Progress in frames: about 2.4 s of recording per grasp at the protocol's pace.
  Progress progress(fmt::format("grasp {}", p.experiment), static_cast<std::int64_t>(planned_grasps * 5 * p.video_fps), "frames");
  std::vector<double> leads;
  for (std::size_t r = 0; r < plans.size(); ++r) {
    GraspRecordingSummary s = WriteRecording(ctx, plans[r], static_cast<int>(r), &progress, &leads);
    result.frames += s.frames;
    for (std::size_t c = 0; c < s.class_frames.size(); ++c) result.class_frames[c] += s.class_frames[c];
    result.bytes += s.bytes;
    LogDebug("{}: {} trials, {} frames", s.name, s.trials, s.frames);
    result.recordings.push_back(std::move(s));
  }
  std::string index = fmt::format(
      "# Index of the recordings of one simulated experiment (docs/grasp-recordings.md).\n"
      "format = \"handpose.grasp-experiment\"\nformat_version = 1\nexperiment = {}\nclasses = {}\n"
      "truth = \"truth\"        # simulator ground truth; never an input of the methods under test\n",
      TomlStr(p.experiment), TomlList(result.class_names));
  for (const auto& s : result.recordings)
    index += fmt::format("\n[[recording]]\nname = {}\ndescriptor = {}\nsubject = {}\nobjects = {}\n", TomlStr(s.name),
                         TomlStr(s.name + "/recording.toml"), TomlStr(s.subject), TomlList(s.objects));
  WriteFileAtomic(out_dir / "experiment.toml", index);
  result.bytes += FileSize(out_dir / "experiment.toml");
  if (!leads.empty()) result.gaze_lead_mean_s = std::accumulate(leads.begin(), leads.end(), 0.0) / static_cast<double>(leads.size());
  result.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return result;
}

}  // namespace handpose::synth
