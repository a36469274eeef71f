#include "grasp_params.hpp"

#include <algorithm>
#include <set>
#include <sstream>

#include <Eigen/Geometry>
#include <fmt/format.h>
#include <toml++/toml.h>

#include "handpose/core/config_keys.hpp"
#include "handpose/core/atomic_file.hpp"
#include "handpose/core/error.hpp"

namespace handpose::synth::grasp {
namespace {

// A table whose every key must be read: Finish() reports the first unread key, so a
// misspelt parameter never silently falls back to its default.
class Table {
 public:
  Table(const toml::table* t, std::string file, std::string path)
      : t_(t), file_(std::move(file)), path_(std::move(path)) {}

  bool Has(const std::string& key) const { return t_ != nullptr && t_->contains(key); }

  double Num(const std::string& key, double def) {
    const toml::node* n = Get(key);
    if (n == nullptr) return def;
    if (auto v = n->value<double>()) return *v;
    Fail(key, "a number", n);
  }
  int Int(const std::string& key, int def) {
    const toml::node* n = Get(key);
    if (n == nullptr) return def;
    if (auto v = n->as_integer()) return static_cast<int>(v->get());
    Fail(key, "an integer", n);
  }
  bool Bool(const std::string& key, bool def) {
    const toml::node* n = Get(key);
    if (n == nullptr) return def;
    if (auto v = n->as_boolean()) return v->get();
    Fail(key, "true or false", n);
  }
  std::string Str(const std::string& key, const std::string& def) {
    const toml::node* n = Get(key);
    if (n == nullptr) return def;
    if (auto v = n->as_string()) return v->get();
    Fail(key, "a string", n);
  }
  std::vector<double> Nums(const std::string& key, std::vector<double> def, std::size_t size = 0) {
    const toml::node* n = Get(key);
    if (n == nullptr) return def;
    const toml::array* a = n->as_array();
    if (a == nullptr) Fail(key, "an array of numbers", n);
    std::vector<double> out;
    for (const toml::node& e : *a) {
      auto v = e.value<double>();
      if (!v) Fail(key, "an array of numbers", n);
      out.push_back(*v);
    }
    if (size && out.size() != size) Fail(key, fmt::format("{} numbers", size), n);
    return out;
  }
  std::vector<std::string> Strs(const std::string& key, std::vector<std::string> def) {
    const toml::node* n = Get(key);
    if (n == nullptr) return def;
    const toml::array* a = n->as_array();
    if (a == nullptr) Fail(key, "an array of strings", n);
    std::vector<std::string> out;
    for (const toml::node& e : *a) {
      auto v = e.value<std::string>();
      if (!v) Fail(key, "an array of strings", n);
      out.push_back(*v);
    }
    return out;
  }
  Eigen::Vector3d Vec3(const std::string& key, const Eigen::Vector3d& def) {
    if (!Has(key)) return def;
    const auto v = Nums(key, {}, 3);
    return {v[0], v[1], v[2]};
  }
  Eigen::Vector2d Vec2(const std::string& key, const Eigen::Vector2d& def) {
    if (!Has(key)) return def;
    const auto v = Nums(key, {}, 2);
    return {v[0], v[1]};
  }
  std::array<double, 3> Rgb(const std::string& key, const std::array<double, 3>& def) {
    if (!Has(key)) return def;
    const auto v = Nums(key, {}, 3);
    for (double c : v)
      if (c < 0 || c > 255) Fail(key, "colour components in [0, 255]", Get(key));
    return {v[0], v[1], v[2]};
  }
  Dist D(const std::string& key, const Dist& def) {
    if (!Has(key)) return def;
    Table s = Sub(key);
    Dist d;
    d.mean = s.Num("mean", def.mean);
    d.sd = s.Num("sd", def.sd);
    d.min = s.Num("min", def.min);
    d.max = s.Num("max", def.max);
    s.Finish();
    if (!(d.sd >= 0 && d.min <= d.mean && d.mean <= d.max)) {
      throw ConfigError(fmt::format("{}: {}: expected sd >= 0 and min <= mean <= max, got mean {} sd {} min {} max {}",
                                    file_, Path(key), d.mean, d.sd, d.min, d.max));
    }
    return d;
  }
  std::map<std::string, double> NumMap(const std::string& key) {
    std::map<std::string, double> out;
    if (!Has(key)) return out;
    Table s = Sub(key);
    for (const auto& [k, v] : *s.t_) out[std::string(k.str())] = s.Num(std::string(k.str()), 0);
    s.Finish();
    return out;
  }
  Table Sub(const std::string& key) {
    const toml::node* n = Get(key);
    if (n == nullptr) return Table(nullptr, file_, Path(key));
    if (!n->is_table()) Fail(key, "a table", n);
    return Table(n->as_table(), file_, Path(key));
  }
  std::vector<Table> Tables(const std::string& key) {
    std::vector<Table> out;
    const toml::node* n = Get(key);
    if (n == nullptr) return out;
    const toml::array* a = n->as_array();
    if (a == nullptr || !a->is_array_of_tables()) Fail(key, "an array of tables [[...]]", n);
    for (std::size_t i = 0; i < a->size(); ++i) out.emplace_back((*a)[i].as_table(), file_, fmt::format("{}[{}]", Path(key), i));
    return out;
  }
  std::vector<std::pair<std::string, Table>> Children() {  // sub-tables by name
    std::vector<std::pair<std::string, Table>> out;
    if (t_ == nullptr) return out;
    for (const auto& [k, v] : *t_) out.emplace_back(std::string(k.str()), Sub(std::string(k.str())));
    return out;
  }
  void Finish() const {
    if (t_ == nullptr) return;
    for (const auto& [k, v] : *t_) {
      if (!used_.count(std::string(k.str())))
        ThrowUnknownKey(file_ + " (docs/synth-grasp.md)", Path(std::string(k.str())),
                        std::vector<std::string>(used_.begin(), used_.end()), static_cast<std::int64_t>(v.source().begin.line));
    }
  }
  [[noreturn]] void Fail(const std::string& key, const std::string& expected, const toml::node* n) const {
    std::ostringstream got;
    if (n) got << "a " << n->type() << " (line " << n->source().begin.line << ")";
    throw ConfigError(fmt::format("{}: {}: expected {}, got {}", file_, Path(key), expected, n ? got.str() : "nothing"));
  }
  std::string Path(const std::string& key) const { return path_.empty() ? key : path_ + "." + key; }
  const std::string& file() const { return file_; }

 private:
  const toml::node* Get(const std::string& key) {
    used_.insert(key);
    return t_ == nullptr ? nullptr : t_->get(key);
  }
  const toml::table* t_;
  std::string file_, path_;
  std::set<std::string> used_;
};

void Positive(const std::string& file, const std::string& key, double v) {
  if (!(v > 0)) throw ConfigError(fmt::format("{}: {}: expected a positive value, got {}", file, key, v));
}

}  // namespace

const RegionParams& GraspParams::Region(const std::string& name) const {
  for (const auto& r : regions)
    if (r.name == name) return r;
  throw ConfigError(fmt::format("{}: expected a [[region]] named '{}'", source.string(), name));
}

const HandTemplate& GraspParams::Hand(const std::string& name) const {
  for (const auto& h : hands)
    if (h.name == name) return h;
  throw ConfigError(fmt::format("{}: expected a [hand.{}] table", source.string(), name));
}

int GraspParams::ClassIndex(const std::string& name) const {
  for (std::size_t i = 0; i < classes.size(); ++i)
    if (classes[i].name == name) return static_cast<int>(i);
  return -1;
}

std::vector<std::string> GraspParams::AnnotatedClasses() const {
  std::vector<std::string> out;
  for (const auto& c : classes)
    if (std::find(out.begin(), out.end(), c.name) == out.end()) out.push_back(c.name);
  return out;
}

GraspParams LoadGraspParams(const std::filesystem::path& path) {
  const std::string file = path.string();
  const std::string text = ReadFile(path);
  toml::table root;
  try {
    root = toml::parse(text, file);
  } catch (const toml::parse_error& e) {
    throw ConfigError(fmt::format("{}:{}:{}: invalid TOML: {}", file, e.source().begin.line, e.source().begin.column,
                                  e.description()));
  }
  Table t(&root, file, "");
  GraspParams p;
  p.source = path;
  if (t.Str("format", "") != "handpose.synth-grasp-params") {
    throw ConfigError(fmt::format("{}: format: expected \"handpose.synth-grasp-params\"", file));
  }
  p.experiment = t.Str("experiment", "");
  if (p.experiment != "bottles" && p.experiment != "stick" && p.experiment != "tasks" && p.experiment != "vr") {
    throw ConfigError(fmt::format("{}: experiment: expected bottles, stick, tasks or vr, got '{}'", file, p.experiment));
  }
  {
    Table d = t.Sub("devices");
    p.video_fps = d.Num("video_fps", p.video_fps);
    p.gaze_rate_hz = d.Num("gaze_rate_hz", p.gaze_rate_hz);
    p.frame_width_px = d.Int("frame_width_px", p.frame_width_px);
    p.frame_height_px = d.Int("frame_height_px", p.frame_height_px);
    p.camera_hfov_deg = d.Num("camera_hfov_deg", p.camera_hfov_deg);
    p.video_quality = d.Int("video_quality", p.video_quality);
    p.render_video = d.Bool("render_video", p.render_video);
    p.sensor_noise = d.Num("sensor_noise", p.sensor_noise);
    p.box_jitter_px = d.Num("box_jitter_px", p.box_jitter_px);
    p.box_dropout_prob = d.Num("box_dropout_prob", p.box_dropout_prob);
    d.Finish();
    Positive(file, "devices.video_fps", p.video_fps);
    Positive(file, "devices.gaze_rate_hz", p.gaze_rate_hz);
    if (p.frame_width_px < 16 || p.frame_height_px < 16 || p.frame_width_px > 4096 || p.frame_height_px > 4096)
      throw ConfigError(fmt::format("{}: devices.frame_*_px: expected 16..4096", file));
    if (!(p.camera_hfov_deg > 10 && p.camera_hfov_deg < 170))
      throw ConfigError(fmt::format("{}: devices.camera_hfov_deg: expected 10..170", file));
  }
  {
    Table s = t.Sub("scene");
    p.eye_cm = s.Vec3("eye_cm", p.eye_cm);
    p.camera_pitch_deg = s.Num("camera_pitch_deg", p.camera_pitch_deg);
    p.head_follow = s.Num("head_follow", p.head_follow);
    p.head_lag_s = s.Num("head_lag_s", p.head_lag_s);
    p.head_sway_deg = s.Num("head_sway_deg", p.head_sway_deg);
    p.hand_home_cm = s.Vec3("hand_home_cm", p.hand_home_cm);
    p.gaze_home_cm = s.Vec3("gaze_home_cm", p.gaze_home_cm);
    if (s.Has("object_homes_cm")) {
      const auto flat = s.Nums("object_homes_cm", {});
      if (flat.empty() || flat.size() % 3) throw ConfigError(fmt::format("{}: scene.object_homes_cm: expected x,y,z triples", file));
      p.object_homes_cm.clear();
      for (std::size_t i = 0; i < flat.size(); i += 3) p.object_homes_cm.emplace_back(flat[i], flat[i + 1], flat[i + 2]);
    }
    p.table_rgb = s.Rgb("table_rgb", p.table_rgb);
    p.wall_rgb = s.Rgb("wall_rgb", p.wall_rgb);
    p.forearm_length_cm = s.Num("forearm_length_cm", p.forearm_length_cm);
    p.elbow_anchor_cm = s.Vec3("elbow_anchor_cm", p.elbow_anchor_cm);
    s.Finish();
    Positive(file, "scene.head_lag_s", p.head_lag_s);
  }
  {
    Table s = t.Sub("protocol");
    p.repetitions = s.Int("repetitions", p.repetitions);
    p.layout = s.Str("layout", p.layout);
    p.tasks_per_recording = s.Int("tasks_per_recording", p.tasks_per_recording);
    s.Finish();
    if (p.repetitions < 1) throw ConfigError(fmt::format("{}: protocol.repetitions: expected >= 1", file));
    if (p.layout != "subject_object" && p.layout != "subject")
      throw ConfigError(fmt::format("{}: protocol.layout: expected subject_object or subject, got '{}'", file, p.layout));
  }
  {
    Table s = t.Sub("timing");
    p.reach_s = s.D("reach_s", p.reach_s);
    p.hold_s = s.D("hold_s", p.hold_s);
    p.release_s = s.D("release_s", p.release_s);
    p.return_s = s.D("return_s", p.return_s);
    p.rest_s = s.D("rest_s", p.rest_s);
    p.lift_cm = s.D("lift_cm", p.lift_cm);
    p.settle_s = s.D("settle_s", p.settle_s);
    p.transport_s = s.D("transport_s", p.transport_s);
    s.Finish();
  }
  {
    Table g = t.Sub("gaze");
    p.lead_mean_s = g.Num("lead_mean_s", p.lead_mean_s);
    p.lead_sd_s = g.Num("lead_sd_s", p.lead_sd_s);
    p.lead_min_s = g.Num("lead_min_s", p.lead_min_s);
    p.lead_max_s = g.Num("lead_max_s", p.lead_max_s);
    p.fixation_s = g.D("fixation_s", p.fixation_s);
    p.saccade_ms_per_deg = g.Num("saccade_ms_per_deg", p.saccade_ms_per_deg);
    p.saccade_intercept_ms = g.Num("saccade_intercept_ms", p.saccade_intercept_ms);
    p.saccade_max_ms = g.Num("saccade_max_ms", p.saccade_max_ms);
    p.accuracy_deg = g.Num("accuracy_deg", p.accuracy_deg);
    p.precision_deg = g.Num("precision_deg", p.precision_deg);
    p.drift_deg_per_s = g.Num("drift_deg_per_s", p.drift_deg_per_s);
    p.microsaccade_deg = g.Num("microsaccade_deg", p.microsaccade_deg);
    p.blink_rate_hz = g.Num("blink_rate_hz", p.blink_rate_hz);
    p.blink_s = g.D("blink_s", p.blink_s);
    p.low_confidence_prob = g.Num("low_confidence_prob", p.low_confidence_prob);
    p.post_touch_dwell_s = g.D("post_touch_dwell_s", p.post_touch_dwell_s);
    p.diverge_fixations_min = g.Int("diverge_fixations_min", p.diverge_fixations_min);
    p.diverge_fixations_max = g.Int("diverge_fixations_max", p.diverge_fixations_max);
    p.gaze_return_s = g.D("gaze_return_s", p.gaze_return_s);
    g.Finish();
    if (!(p.lead_min_s >= 0 && p.lead_min_s <= p.lead_mean_s && p.lead_mean_s <= p.lead_max_s))
      throw ConfigError(fmt::format("{}: gaze.lead_*: expected 0 <= lead_min_s <= lead_mean_s <= lead_max_s", file));
    if (p.diverge_fixations_min < 0 || p.diverge_fixations_max < p.diverge_fixations_min)
      throw ConfigError(fmt::format("{}: gaze.diverge_fixations_*: expected 0 <= min <= max", file));
  }
  {
    Table v = t.Sub("vr");
    p.vr_glitch_retry_prob = v.Num("retry_prob", p.vr_glitch_retry_prob);
    p.vr_glitch_jump_prob = v.Num("orientation_jump_prob", p.vr_glitch_jump_prob);
    p.vr_glitch_wrong_prob = v.Num("wrong_grasp_prob", p.vr_glitch_wrong_prob);
    p.vr_glitch_reset_prob = v.Num("reset_glitch_prob", p.vr_glitch_reset_prob);
    p.vr_dropout_prob = v.Num("dropout_prob", p.vr_dropout_prob);
    v.Finish();
  }
  for (Table& s : t.Tables("subject")) {
    SubjectParams sp;
    sp.name = s.Str("name", "");
    sp.time_scale = s.Num("time_scale", 1.0);
    sp.idle_scale = s.Num("idle_scale", 1.0);
    sp.lead_offset_s = s.Num("lead_offset_s", 0.0);
    sp.hold_fixation_prob = s.Num("hold_fixation_prob", 0.0);
    sp.body_to_neck_prob = s.Num("body_to_neck_prob", 0.0);
    sp.skin_rgb = s.Rgb("skin_rgb", sp.skin_rgb);
    sp.calibration_error_deg = s.Vec2("calibration_error_deg", sp.calibration_error_deg);
    s.Finish();
    if (sp.name.empty()) throw ConfigError(fmt::format("{}: [[subject]]: expected a name", file));
    Positive(file, "subject.time_scale", sp.time_scale);
    Positive(file, "subject.idle_scale", sp.idle_scale);
    p.subjects.push_back(sp);
  }
  for (Table& s : t.Tables("object")) {
    ObjectParams o;
    o.name = s.Str("name", "");
    const std::string kind = s.Str("kind", "bottle");
    if (kind != "bottle" && kind != "stick") throw ConfigError(fmt::format("{}: object.kind: expected bottle or stick", file));
    o.kind = kind == "stick" ? ShapeKind::kStick : ShapeKind::kBottle;
    o.duration_scale = s.Num("duration_scale", 1.0);
    o.body_radius_cm = s.Num("body_radius_cm", o.body_radius_cm);
    o.body_height_cm = s.Num("body_height_cm", o.body_height_cm);
    o.shoulder_height_cm = s.Num("shoulder_height_cm", o.shoulder_height_cm);
    o.neck_radius_cm = s.Num("neck_radius_cm", o.neck_radius_cm);
    o.neck_height_cm = s.Num("neck_height_cm", o.neck_height_cm);
    o.cap_radius_cm = s.Num("cap_radius_cm", o.cap_radius_cm);
    o.cap_height_cm = s.Num("cap_height_cm", o.cap_height_cm);
    o.length_cm = s.Num("length_cm", o.length_cm);
    o.radius_cm = s.Num("radius_cm", o.radius_cm);
    o.marks_cm = s.Nums("marks_cm", {});
    o.mark_widths_cm = s.Nums("mark_widths_cm", std::vector<double>(o.marks_cm.size(), 2.0));
    o.rgb = s.Rgb("rgb", o.rgb);
    o.cap_rgb = s.Rgb("cap_rgb", o.cap_rgb);
    o.label_rgb = s.Rgb("label_rgb", o.label_rgb);
    o.label_from = s.Num("label_from", o.label_from);
    o.label_to = s.Num("label_to", o.label_to);
    s.Finish();
    if (o.name.empty()) throw ConfigError(fmt::format("{}: [[object]]: expected a name", file));
    if (o.mark_widths_cm.size() != o.marks_cm.size())
      throw ConfigError(fmt::format("{}: object {}: expected one mark width per mark", file, o.name));
    for (double v : {o.body_radius_cm, o.body_height_cm, o.neck_radius_cm, o.cap_radius_cm, o.length_cm, o.radius_cm})
      Positive(file, "object " + o.name + " dimensions", v);
    p.objects.push_back(o);
  }
  for (Table& s : t.Tables("region")) {
    RegionParams r;
    r.name = s.Str("name", "");
    r.anchor = s.Str("anchor", "body");
    r.offset_cm = s.Vec3("offset_cm", r.offset_cm);
    r.sd_cm = s.Vec3("sd_cm", r.sd_cm);
    s.Finish();
    p.regions.push_back(r);
  }
  {
    Table h = t.Sub("hand");
    for (auto& [name, s] : h.Children()) {
      if (name == "rest" || name == "open") {
        (name == "rest" ? p.rest_pose_deg : p.open_pose_deg) = s.NumMap("pose_deg");
        s.Finish();
        continue;
      }
      HandTemplate ht;
      ht.name = name;
      ht.fingers_dir = s.Vec3("fingers_dir", ht.fingers_dir);
      ht.back_dir = s.Vec3("back_dir", ht.back_dir);
      ht.wrist_offset_cm = s.Vec3("wrist_offset_cm", ht.wrist_offset_cm);
      ht.pose_deg = s.NumMap("pose_deg");
      s.Finish();
      if (ht.fingers_dir.norm() < 1e-6 || ht.back_dir.norm() < 1e-6 ||
          ht.fingers_dir.normalized().cross(ht.back_dir.normalized()).norm() < 0.2)
        throw ConfigError(fmt::format("{}: hand.{}: expected non-parallel fingers_dir and back_dir", file, name));
      p.hands.push_back(ht);
    }
    h.Finish();
  }
  for (Table& s : t.Tables("class")) {
    ClassParams c;
    c.name = s.Str("name", "");
    c.hand = s.Str("hand", "");
    c.contact = s.Str("contact", "");
    c.gaze = s.Str("gaze", c.contact);
    c.group = s.Str("group", "");
    c.duration_scale = s.Num("duration_scale", 1.0);
    c.preference = s.Num("preference", 1.0);
    s.Finish();
    if (!(c.preference > 0)) throw ConfigError(fmt::format("{}: class {}: preference: expected > 0, got {}", file, c.name, c.preference));
    p.Hand(c.hand);
    p.Region(c.contact);
    p.Region(c.gaze);
    if (p.ClassIndex(c.name) >= 0) throw ConfigError(fmt::format("{}: [[class]] '{}' is defined twice", file, c.name));
    p.classes.push_back(c);
  }
  for (Table& s : t.Tables("task")) {
    TaskParams tp;
    tp.name = s.Str("name", "");
    tp.transport = s.Str("transport", "lift");
    tp.gaze = s.Str("gaze", "grasp");
    tp.grasp_fixation_prob = s.Num("grasp_fixation_prob", tp.grasp_fixation_prob);
    tp.variants = s.Strs("variants", {});
    tp.every_other = s.Bool("every_other", false);
    s.Finish();
    static const std::set<std::string> kTransports{"lift", "in_place", "swap", "shake", "lay_flat",
                                                   "upside_down", "stack", "move_closer", "roll"};
    static const std::set<std::string> kGaze{"grasp", "between", "destination", "label"};
    if (!kTransports.count(tp.transport)) throw ConfigError(fmt::format("{}: task {}: unknown transport '{}'", file, tp.name, tp.transport));
    if (!kGaze.count(tp.gaze)) throw ConfigError(fmt::format("{}: task {}: unknown gaze '{}'", file, tp.name, tp.gaze));
    for (const auto& v : tp.variants) {
      const bool is_group = std::any_of(p.classes.begin(), p.classes.end(), [&](const ClassParams& c) { return c.group == v; });
      if (p.ClassIndex(v) < 0 && !is_group)
        throw ConfigError(fmt::format("{}: task {}: expected a [[class]] or a class group named '{}'", file, tp.name, v));
    }
    p.tasks.push_back(tp);
  }
  t.Finish();
  if (p.subjects.empty() || p.objects.empty() || p.classes.empty())
    throw ConfigError(fmt::format("{}: expected at least one [[subject]], [[object]] and [[class]]", file));
  if (p.experiment == "tasks" && p.tasks.empty()) throw ConfigError(fmt::format("{}: expected [[task]] tables", file));
  if (p.object_homes_cm.size() < (p.experiment == "tasks" ? p.objects.size() : 1))
    throw ConfigError(fmt::format("{}: scene.object_homes_cm: expected one home per object", file));
  return p;
}

}  // namespace handpose::synth::grasp
