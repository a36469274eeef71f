// handpose-synth grasp --experiment bottles: protocol counts, the device files read back with
// the io readers and OpenCV, the gaze lead recomputed from the exported gaze and boxes,
// hand masks against an independent projection of the true hand, determinism.
#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <set>

#include <Eigen/Geometry>

#include "handpose/core/error.hpp"
#include "handpose/io/annotations.hpp"
#include "handpose/eyetracking/gaze.hpp"
#include "handpose/io/h5_file.hpp"
#include "handpose/kinematics/forward_kinematics.hpp"
#include "handpose/kinematics/hand_model.hpp"
#include "handpose/synth/grasp.hpp"
#include "handpose/synth/grasp_writers.hpp"
#include "testing/testing.hpp"

namespace handpose {
namespace {
namespace HANDPOSE_TEST_FILE_ID {

namespace fs = std::filesystem;
using synth::GraspExperiment;

constexpr int kW = 160, kH = 120;

synth::GraspResult Simulate(const fs::path& out, double scale, std::uint64_t seed, bool video = true, int w = kW, int h = kH) {
  synth::GraspOptions o;
  o.experiment = GraspExperiment::kBottles;
  o.scale = scale;
  o.seed = seed;
  o.frame_width_px = w;
  o.frame_height_px = h;
  o.video = video;
  return synth::SimulateGrasp(o, out, Provenance{});
}

std::vector<std::string> Grasps(const synth::GraspResult& r) { return {r.class_names.begin() + 1, r.class_names.end()}; }

io::AnnotationReadOptions AnnOptions(const std::vector<std::string>& names, std::optional<double> length = std::nullopt) {
  io::AnnotationReadOptions o;
  o.grasp_names = names;
  o.recording_length = length;
  return o;
}

// One shared run: 5 sets of the 5 grasps over 5 recordings (every subject, every bottle).
class BottlesTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new testing::TempDir();
    result_ = new synth::GraspResult(Simulate(dir_->path() / "b", 0.05, 3));
  }
  static void TearDownTestSuite() {
    delete result_;
    delete dir_;
  }
  static fs::path Rec(const std::string& name) { return dir_->path() / "b" / name; }
  static testing::TempDir* dir_;
  static synth::GraspResult* result_;
};
testing::TempDir* BottlesTest::dir_ = nullptr;
synth::GraspResult* BottlesTest::result_ = nullptr;

TEST_F(BottlesTest, ProtocolCountsAtScale) {
  const auto& r = *result_;
  ASSERT_EQ(r.class_names, (std::vector<std::string>{"idle", "body_normal", "body_backhand", "neck_normal",
                                                     "top_precision", "top_wrapping"}));
  ASSERT_EQ(r.recordings.size(), 5u);
  std::set<std::string> subjects, objects;
  std::map<std::string, int> per_class;
  int trials = 0;
  for (const auto& rec : r.recordings) {
    subjects.insert(rec.subject);
    objects.insert(rec.objects.begin(), rec.objects.end());
    const auto ann = io::ReadGraspAnnotations(Rec(rec.name) / "annotations.csv",
                                              AnnOptions(Grasps(r), static_cast<double>(rec.frames)));
    EXPECT_EQ(ann.unit, io::AnnotationUnit::kFrames);
    for (const auto& a : ann.items) {
      ++per_class[a.grasp_name];
      EXPECT_EQ(a.trial, rec.name);
      ASSERT_TRUE(a.touch.has_value());
    }
    trials += static_cast<int>(ann.items.size());
  }
  EXPECT_EQ(subjects.size(), 5u);
  EXPECT_EQ(objects.size(), 4u);
  EXPECT_EQ(trials, 25);
  for (const auto& name : Grasps(r)) EXPECT_EQ(per_class[name], 5) << name;
  // Table 6.1: about 5x as many idle frames as any one grasp; 58308 frames for 500 grasps.
  const double per_grasp = static_cast<double>(r.frames) / trials;
  EXPECT_GT(per_grasp, 0.8 * 58308.0 / 500);
  EXPECT_LT(per_grasp, 1.2 * 58308.0 / 500);
  for (std::size_t c = 1; c < r.class_frames.size(); ++c) {
    const double ratio = static_cast<double>(r.class_frames[0]) / static_cast<double>(r.class_frames[c]);
    EXPECT_GT(ratio, 3.5) << r.class_names[c];
    EXPECT_LT(ratio, 7.0) << r.class_names[c];
  }
}

TEST_F(BottlesTest, FilesReadBackWithIoReadersAndOpenCv) {
  for (const auto& rec : result_->recordings) {
    const fs::path d = Rec(rec.name);
    const synth::VideoInfo v = synth::ProbeVideo(d / "world.avi");
    EXPECT_EQ(v.frames, rec.frames) << rec.name;
    EXPECT_DOUBLE_EQ(v.fps, 24.0);
    EXPECT_EQ(v.width, kW);
    EXPECT_EQ(v.height, kH);
    const auto ts = io::ReadPupilTimestamps(d / "world_timestamps.npy");
    ASSERT_EQ(static_cast<std::int64_t>(ts.size()), rec.frames);
    EXPECT_NEAR(ts[1] - ts[0], 1.0 / 24, 1e-9);
    io::GazeReadOptions go;
    go.frame_size = io::FrameSize{kW, kH};
    const io::GazeRecording g = io::ReadGaze(d / "exports" / "000" / "gaze_positions.csv", go);
    EXPECT_EQ(g.format, io::GazeFormat::kPupilCsv);
    EXPECT_EQ(static_cast<std::int64_t>(g.samples.size()), rec.gaze_samples);
    EXPECT_NEAR(g.nominal_rate_hz, 60.0, 1.0);
    ASSERT_TRUE(g.clock.unix_offset_s.has_value());  // info.player.json was found
    // Realistic confidence: mostly high, some low-confidence samples and blinks.
    std::size_t low = 0, blink = 0;
    for (const auto& s : g.samples) {
      low += s.confidence < 0.6;
      blink += s.confidence < 0.1;
      EXPECT_EQ(s.eye, io::GazeEye::kBinocular);
      ASSERT_TRUE(s.point_3d_mm.has_value());
    }
    EXPECT_GT(low, 0u);
    EXPECT_LT(static_cast<double>(low), 0.2 * static_cast<double>(g.samples.size()));
    EXPECT_GT(blink, 0u);
    io::ObjectBoxReadOptions bo;
    bo.frame_width_px = kW;
    bo.frame_height_px = kH;
    bo.num_frames = rec.frames;
    const auto boxes = io::ReadObjectBoxes(d / "boxes.csv", bo);
    EXPECT_GT(static_cast<double>(boxes.boxes.size()), 0.85 * static_cast<double>(rec.frames));
    EXPECT_EQ(boxes.boxes.front().object, rec.objects.front());
  }
}

// Reads truth/<rec>.h5 datasets the tests need.
struct Truth {
  std::vector<double> touch_s, onset_s, lead_s;
  std::vector<std::int32_t> touch_frame, on_grasp, annotated;
  double clock0 = 0, focal = 0;
};
Truth ReadTruth(const fs::path& p) {
  io::H5Reader r(p, synth::kGraspTruthFormat, synth::kGraspTruthFormatVersion);
  Truth t;
  t.touch_s = r.ReadVector<double>("trials/touch_s");
  t.onset_s = r.ReadVector<double>("trials/fixation_onset_s");
  t.lead_s = r.ReadVector<double>("trials/gaze_lead_s");
  t.touch_frame = r.ReadVector<std::int32_t>("trials/touch_frame");
  t.on_grasp = r.ReadVector<std::int32_t>("trials/gaze_on_grasp");
  t.annotated = r.ReadVector<std::int32_t>("trials/annotated_class");
  t.clock0 = r.ReadAttrDouble("/", "gaze_clock_offset_s");
  t.focal = r.ReadAttrDouble("/", "focal_px");
  return t;
}

// The gaze lead as one would measure it on the recording: the earliest time from which every
// usable gaze sample up to the touching frame lies on the target's box in its frame (grown by 2 deg).
std::vector<double> LeadsFromExport(const fs::path& rec, double focal_px) {
  io::GazeReadOptions go;
  go.frame_size = io::FrameSize{kW, kH};
  const io::GazeRecording g = io::ReadGaze(rec / "exports" / "000" / "gaze_positions.csv", go);
  const auto ts = io::ReadPupilTimestamps(rec / "world_timestamps.npy");
  const auto ann = io::ReadGraspAnnotations(rec / "annotations.csv",
                                            AnnOptions({"body_normal", "body_backhand", "neck_normal", "top_precision", "top_wrapping"}));
  const auto boxes = io::ReadObjectBoxes(rec / "boxes.csv");
  const double margin = focal_px * std::tan(2.0 * M_PI / 180);
  std::vector<double> leads;
  for (const auto& a : ann.items) {
    const auto touch_frame = static_cast<std::int64_t>(*a.touch);
    const double touch_t = ts[static_cast<std::size_t>(touch_frame)];
    double earliest = NAN;
    // Walk backwards from the touch over usable samples while they stay on the box.
    for (std::size_t i = g.samples.size(); i-- > 0;) {
      const auto& s = g.samples[i];
      if (s.time_s > touch_t) continue;
      if (s.time_s < touch_t - 2.5) break;
      if (!s.valid || s.confidence < 0.6) continue;
      // The box of the sample's own video frame (the head turns while the eyes fixate),
      // or the nearest earlier one when the detector dropped it.
      const io::ObjectBox* box = nullptr;
      for (std::int64_t k = s.frame_index; k >= 0 && !box && k > s.frame_index - 5; --k) box = boxes.Find(k, boxes.boxes.front().object);
      if (!box) break;
      const Eigen::Vector2d px = io::NormToPixels(s.position_norm, {kW, kH});
      const bool inside = px.x() >= box->x_px - margin && px.x() <= box->x_px + box->w_px + margin &&
                          px.y() >= box->y_px - margin && px.y() <= box->y_px + box->h_px + margin;
      if (!inside) break;
      earliest = s.time_s;
    }
    leads.push_back(touch_t - earliest);
  }
  return leads;
}

TEST_F(BottlesTest, GazeLeadInTruthMatchesTheExportedGaze) {
  int compared = 0;
  for (const auto& rec : result_->recordings) {
    const Truth t = ReadTruth(dir_->path() / "b" / "truth" / (rec.name + ".h5"));
    const auto ts = io::ReadPupilTimestamps(Rec(rec.name) / "world_timestamps.npy");
    const std::vector<double> measured = LeadsFromExport(Rec(rec.name), t.focal);
    ASSERT_EQ(measured.size(), t.lead_s.size());
    for (std::size_t i = 0; i < measured.size(); ++i) {
      // The lead at the annotated (frame-quantised) touching point.
      const double touch_clock = ts[static_cast<std::size_t>(t.touch_frame[i])];
      const double truth_lead = touch_clock - (t.onset_s[i] + t.clock0);
      ASSERT_TRUE(std::isfinite(measured[i])) << rec.name << " trial " << i;
      EXPECT_NEAR(measured[i], truth_lead, 1.0 / 24) << rec.name << " trial " << i;
      // And the truth's own lead (exact touch time) differs from it by less than a frame.
      EXPECT_NEAR(t.lead_s[i], truth_lead, 1.0 / 24 + 1e-9);
      ++compared;
    }
  }
  EXPECT_EQ(compared, 25);
}

TEST(BottlesLead, MeanOverManyTrialsMatchesTheConfiguredMean) {
  testing::TempDir dir;
  const auto r = Simulate(dir.path() / "b", 0.25, 11, /*video=*/false, 48, 36);  // 125 grasps, no video
  // Configured: population mean 0.726 s plus the subject offsets (grasp-weighted).
  const std::map<std::string, double> offset = {{"S1", -0.05}, {"S2", 0.10}, {"S3", 0.0}, {"S4", -0.12}, {"S5", 0.07}};
  double expected = 0, sum = 0, sum2 = 0;
  int n = 0;
  for (const auto& rec : r.recordings) {
    const Truth t = ReadTruth(dir.path() / "b" / "truth" / (rec.name + ".h5"));
    for (double l : t.lead_s) {
      expected += 0.726 + offset.at(rec.subject);
      sum += l;
      sum2 += l * l;
      ++n;
    }
  }
  ASSERT_EQ(n, 125);
  expected /= n;
  const double mean = sum / n, sd = std::sqrt(sum2 / n - mean * mean);
  EXPECT_NEAR(mean, expected, 3 * 0.2 / std::sqrt(n));
  EXPECT_NEAR(r.gaze_lead_mean_s, mean, 1e-9);
  EXPECT_GT(sd, 0.12);  // varies by subject and trial
  EXPECT_LT(sd, 0.3);
}

// Camera from the truth's head pose, written independently of the simulator's code:
// forward = (sin yaw cos pitch, cos yaw cos pitch, -sin pitch), right = (cos yaw, -sin yaw, 0).
bool ProjectIntoImage(const Eigen::Vector3d& p, const Eigen::Vector3d& cam, double yaw, double pitch, double f) {
  const Eigen::Vector3d fw(std::sin(yaw) * std::cos(pitch), std::cos(yaw) * std::cos(pitch), -std::sin(pitch));
  const Eigen::Vector3d right(std::cos(yaw), -std::sin(yaw), 0);
  const Eigen::Vector3d down = fw.cross(right);
  const Eigen::Vector3d d = p - cam;
  const double z = d.dot(fw);
  if (z < 5) return false;
  const double u = kW / 2.0 + f * d.dot(right) / z, v = kH / 2.0 + f * d.dot(down) / z;
  return u > 4 && u < kW - 4 && v > 4 && v < kH - 4;
}

TEST_F(BottlesTest, HandMaskIsNonEmptyWhileTheHandIsInView) {
  const auto model = kinematics::HandModel::FromToml(testing::SourceDir() / "configs" / "hand" / "default-48dof.toml");
  kinematics::HandModelData data(model);
  const auto& rec = result_->recordings.front();
  io::H5Reader r(dir_->path() / "b" / "truth" / (rec.name + ".h5"), synth::kGraspTruthFormat, 1);
  const auto pose = r.ReadArray<double>("frames/hand_pose");
  const auto cam = r.ReadArray<double>("frames/camera_position");
  const auto yp = r.ReadArray<double>("frames/camera_yaw_pitch");
  const auto bits = r.ReadArray<std::uint8_t>("frames/hand_mask_bits");
  const auto pixels = r.ReadVector<std::int32_t>("frames/hand_pixels");
  const double f = r.ReadAttrDouble("/", "focal_px");
  const auto n = static_cast<std::size_t>(rec.frames);
  ASSERT_EQ(bits.dims, (io::H5Dims{n, kH, (kW + 7) / 8}));
  const std::size_t dofs = static_cast<std::size_t>(model.num_dofs());
  int in_view = 0, out_of_view_empty = 0;
  for (std::size_t k = 0; k < n; ++k) {
    // Unpacked mask pixel count (numpy.unpackbits order) equals the stored count.
    int count = 0;
    for (std::size_t b = 0; b < kH * ((kW + 7) / 8); ++b) count += __builtin_popcount(bits.data[k * kH * ((kW + 7) / 8) + b]);
    ASSERT_EQ(count, pixels[k]) << "frame " << k;
    kinematics::ForwardKinematics(model, Eigen::Map<const Eigen::VectorXd>(pose.data.data() + k * dofs, static_cast<Eigen::Index>(dofs)), &data);
    const Eigen::Vector3d c(cam.data[3 * k], cam.data[3 * k + 1], cam.data[3 * k + 2]);
    int visible_joints = 0;
    for (const auto& j : data.joint_world) visible_joints += ProjectIntoImage(j.translation(), c, yp.data[2 * k], yp.data[2 * k + 1], f);
    if (visible_joints >= 4) {
      ++in_view;
      EXPECT_GT(pixels[k], 30) << "frame " << k << ": " << visible_joints << " joints in view but an empty mask";
    } else if (visible_joints == 0 && pixels[k] == 0) {
      ++out_of_view_empty;
    }
  }
  EXPECT_GT(in_view, static_cast<int>(n / 3));  // the hand is in view during reaches and grasps
}

TEST(BottlesDeterminism, SameSeedSameGazeAndPixels) {
  testing::TempDir a, b, c;
  const auto ra = Simulate(a.path(), 0.01, 5), rb = Simulate(b.path(), 0.01, 5), rc = Simulate(c.path(), 0.01, 6);
  const std::string rec = ra.recordings.front().name;
  const fs::path g = fs::path(rec) / "exports" / "000" / "gaze_positions.csv";
  EXPECT_EQ(testing::ReadText(a / g.string()), testing::ReadText(b / g.string()));
  EXPECT_NE(testing::ReadText(a / g.string()), testing::ReadText(c / g.string()));
  const auto fa = synth::ReadVideoFrameRgb(a.path() / rec / "world.avi", 0);
  const auto fb = synth::ReadVideoFrameRgb(b.path() / rec / "world.avi", 0);
  const auto fc = synth::ReadVideoFrameRgb(c.path() / rec / "world.avi", 0);
  ASSERT_EQ(fa.size(), static_cast<std::size_t>(kW * kH * 3));
  EXPECT_EQ(fa, fb);
  EXPECT_NE(fa, fc);
}

TEST(BottlesScale, FramesProportionalToScale) {
  testing::TempDir a, b;
  const auto r1 = Simulate(a.path(), 0.05, 2, false, 48, 36), r2 = Simulate(b.path(), 0.1, 2, false, 48, 36);
  const double ratio = static_cast<double>(r2.frames) / static_cast<double>(r1.frames);
  EXPECT_GT(ratio, 1.8);
  EXPECT_LT(ratio, 2.2);
  EXPECT_EQ(r2.recordings.size(), 10u);
  EXPECT_FALSE(fs::exists(a.path() / r1.recordings.front().name / "world.avi"));  // --no-video
}

TEST(BottlesParams, UnknownKeyIsAConfigErrorNamingTheKey) {
  testing::TempDir dir;
  std::string text = testing::ReadText(testing::SourceDir() / "configs" / "synth" / "grasp-bottles.toml");
  text.replace(text.find("lead_sd_s"), 9, "lead_sdd_s");
  testing::WriteText(dir / "p.toml", text);
  synth::GraspOptions o;
  o.params = dir / "p.toml";
  o.scale = 0.01;
  try {
    synth::SimulateGrasp(o, dir / "out", Provenance{});
    FAIL() << "expected a ConfigError";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("gaze.lead_sdd_s"), std::string::npos) << e.what();
  }
  o.params.clear();
  o.scale = 0;
  EXPECT_THROW(synth::SimulateGrasp(o, dir / "out", Provenance{}), UsageError);
}

}  // namespace HANDPOSE_TEST_FILE_ID
}  // namespace
}  // namespace handpose
