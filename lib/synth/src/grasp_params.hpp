// Behavioural and scene parameters of the grasp-experiment simulators, read from
// configs/synth/grasp-<experiment>.toml (schema and thesis sources: docs/synth-grasp.md).
// Lengths cm, times s, angles deg in the file; the structs keep the file's units.
#pragma once

#include <array>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include <Eigen/Core>

namespace handpose::synth::grasp {

// A truncated normal: draws outside [min, max] are redrawn (then clamped).
struct Dist {
  double mean = 0, sd = 0, min = 0, max = 0;
};

struct SubjectParams {
  std::string name;
  double time_scale = 1.0;       // grasp (begin..end) durations
  double idle_scale = 1.0;       // return + rest durations
  double lead_offset_s = 0.0;    // added to the population gaze-lead mean
  double hold_fixation_prob = 0;  // keeps fixating the grasp site while the object is held
  double body_to_neck_prob = 0;  // looks at the neck during body grasps (thesis §6.6, subject 5)
  std::array<double, 3> skin_rgb{200, 160, 130};
  Eigen::Vector2d calibration_error_deg = Eigen::Vector2d::Zero();  // systematic gaze offset
};

enum class ShapeKind { kBottle, kStick };

struct ObjectParams {
  std::string name;
  ShapeKind kind = ShapeKind::kBottle;
  double duration_scale = 1.0;
  // Bottle profile (surface of revolution about the object z axis, base at z = 0).
  double body_radius_cm = 3.5, body_height_cm = 15, shoulder_height_cm = 4, neck_radius_cm = 1.4,
         neck_height_cm = 5, cap_radius_cm = 1.5, cap_height_cm = 1.8;
  // Stick: along the object x axis, centred, lying on the table.
  double length_cm = 60, radius_cm = 1.5;
  std::vector<double> marks_cm;        // mark centres along x
  std::vector<double> mark_widths_cm;  // tape widths (asymmetric, thesis fig. 6.19)
  std::array<double, 3> rgb{120, 160, 200}, cap_rgb{240, 240, 240}, label_rgb{220, 60, 50};
  double label_from = 0.35, label_to = 0.7;  // label band, fraction of the body height
};

// A named point on an object (anchor + offset, object frame) with a scatter.
struct RegionParams {
  std::string name;
  std::string anchor;              // body | neck | top | mark<k> | cap
  Eigen::Vector3d offset_cm = Eigen::Vector3d::Zero();  // object frame; x right, z up (upright object)
  Eigen::Vector3d sd_cm = Eigen::Vector3d::Constant(0.5);
};

struct HandTemplate {
  std::string name;
  Eigen::Vector3d fingers_dir = Eigen::Vector3d::UnitY();  // hand +x in the world at contact
  Eigen::Vector3d back_dir = Eigen::Vector3d::UnitZ();     // hand +z (dorsal) in the world
  Eigen::Vector3d wrist_offset_cm = Eigen::Vector3d::Zero();  // wrist - contact point, world
  std::map<std::string, double> pose_deg;  // finger DOFs at contact (others 0)
};

struct ClassParams {
  std::string name;           // class name written to annotations (tasks: the fine grasp variant)
  std::string hand;           // HandTemplate name
  std::string contact;        // region the hand contacts (its anchor + offset; no scatter)
  std::string gaze;           // region fixated before contact
  // tasks: the family the variant belongs to (truth only: never annotated; it drives the
  // object-state rules and is what co-clustering should find).
  std::string group;
  double duration_scale = 1.0;
  double preference = 1.0;    // tasks: relative chance of being chosen among a task's variants
  const std::string& Family() const { return group.empty() ? name : group; }
};

struct TaskParams {
  std::string name;
  std::string transport;      // lift | in_place | swap | shake | lay_flat | upside_down | stack | move_closer
  std::string gaze;           // grasp | between | destination | label
  double grasp_fixation_prob = 0.2;  // fixates the grasp site instead of the task location
  std::vector<std::string> variants;  // ClassParams names or groups (all their classes), filtered by object state
  bool every_other = false;
};

struct GraspParams {
  std::filesystem::path source;
  std::string experiment;
  // devices
  double video_fps = 24, gaze_rate_hz = 60;
  int frame_width_px = 320, frame_height_px = 240;
  double camera_hfov_deg = 60;
  int video_quality = 80;
  bool render_video = true;
  // scene (world: table top z = 0, x right, y away from the subject, z up; cm)
  Eigen::Vector3d eye_cm{0, 0, 45};
  double camera_pitch_deg = 40, head_follow = 0.15, head_lag_s = 0.25, head_sway_deg = 0.5;
  Eigen::Vector3d hand_home_cm{22, 12, 0}, gaze_home_cm{-20, 28, 0};
  std::vector<Eigen::Vector3d> object_homes_cm{{4, 45, 0}};
  std::array<double, 3> table_rgb{150, 110, 80}, wall_rgb{200, 200, 195};
  double forearm_length_cm = 26;
  Eigen::Vector3d elbow_anchor_cm{32, -14, 8};  // the forearm points from the wrist towards this
  // protocol
  int repetitions = 5;
  std::string layout = "subject_object";  // subject_object | subject (stick, tasks)
  int tasks_per_recording = 20;
  double sensor_noise = 2.0;  // pixel noise (8-bit units, sd)
  double box_jitter_px = 1.0, box_dropout_prob = 0.01;
  // timing
  Dist reach_s{0.95, 0.12, 0.625, 1.6}, hold_s{1.2, 0.25, 0.5, 2.5}, release_s{0.3, 0.06, 0.15, 0.6};
  Dist return_s{0.75, 0.12, 0.4, 1.3}, rest_s{1.6, 0.35, 0.7, 3.5}, lift_cm{12, 3, 4, 20};
  Dist settle_s{0.2, 0.05, 0.08, 0.4};     // tasks: touch -> firm grasp (annotated end)
  Dist transport_s{1.6, 0.4, 0.6, 3.5};     // tasks: manipulation after the grasp
  // gaze
  double lead_mean_s = 0.726, lead_sd_s = 0.18, lead_min_s = 0.25, lead_max_s = 1.6;
  Dist fixation_s{0.28, 0.07, 0.15, 0.6};
  double saccade_ms_per_deg = 2.2, saccade_intercept_ms = 21, saccade_max_ms = 80;
  double accuracy_deg = 0.7, precision_deg = 0.15, drift_deg_per_s = 0.3, microsaccade_deg = 0.4;
  double blink_rate_hz = 0.25;
  Dist blink_s{0.15, 0.04, 0.08, 0.3};
  double low_confidence_prob = 0.03;
  Dist post_touch_dwell_s{0.25, 0.12, 0.05, 0.6};
  int diverge_fixations_min = 1, diverge_fixations_max = 3;
  Dist gaze_return_s{0.35, 0.15, 0.05, 0.9};  // after the end of a grasp, back to the gaze home
  // VR
  double vr_glitch_retry_prob = 0.04, vr_glitch_jump_prob = 0.03, vr_glitch_wrong_prob = 0.02,
         vr_glitch_reset_prob = 0.01, vr_dropout_prob = 0.004;
  std::vector<SubjectParams> subjects;
  std::vector<ObjectParams> objects;
  std::vector<RegionParams> regions;
  std::vector<HandTemplate> hands;
  std::vector<ClassParams> classes;
  std::vector<TaskParams> tasks;
  std::map<std::string, double> rest_pose_deg, open_pose_deg;

  const RegionParams& Region(const std::string& name) const;
  const HandTemplate& Hand(const std::string& name) const;
  int ClassIndex(const std::string& name) const;  // -1 when absent
  // Annotated class names, as a labeller names them: the [[class]] names (id = index + 1).
  // Tasks annotate the fine variant; the groups stay in the truth file.
  std::vector<std::string> AnnotatedClasses() const;
};

// Throws IoError (unreadable) or ConfigError naming the file and the key (unknown keys,
// wrong types, inconsistent references, values out of range).
GraspParams LoadGraspParams(const std::filesystem::path& path);

}  // namespace handpose::synth::grasp
