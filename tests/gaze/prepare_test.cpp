// Preprocessing to grasp samples (thesis §6.5) on hand-built recordings: gaze
// resampled to frames with low confidence dropped, relative to the box corner,
// labels from the annotations, resized frames and hand crops, each checked
// against an independent computation in the test; malformed inputs; the VR path.
#include <gtest/gtest.h>

#include <cmath>

#include "handpose/core/error.hpp"
#include "handpose/gaze/prepare.hpp"
#include "handpose/gaze/segmentation.hpp"
#include "synthetic_recording.hpp"

namespace handpose::gaze {
namespace {
namespace HANDPOSE_TEST_FILE_ID {

namespace fs = std::filesystem;

// x ramps with time (so interval means are distinguishable), every 5th sample low confidence.
std::vector<test::GazeScriptSample> RampGaze(double duration_s) {
  std::vector<test::GazeScriptSample> g;
  for (int k = 0; k / 60.0 <= duration_s; ++k) {
    const double t = k / 60.0;
    g.push_back({t, 0.2 + 0.2 * t, 0.5 + 0.05 * std::sin(7 * t), k % 5 == 0 ? 0.3 : 0.9});
  }
  return g;
}

struct Fixture {
  testing::TempDir tmp;
  test::SceneSpec scene;
  std::vector<test::GazeScriptSample> gaze;
  test::BuiltRecording built;
  Fixture() {
    scene.num_frames = 48;  // 2 s at 24 fps
    gaze = RampGaze(1.99);
    built = test::BuildRecording(tmp / "rec", scene, gaze, {{"body_normal", 0.5, 1.0, 1.5}}, "s1_o1",
                                 [](int k) { return k < 10 || k > 12; });
  }
};

TEST(Prepare, GazeLabelsAndTouchMatchIndependentComputation) {
  Fixture f;
  PrepareOptions o;
  o.images = false;
  PrepareSummary sum;
  const io::GraspSamples s = PrepareGraspSamples(f.built.descriptor, o, &sum);
  ASSERT_EQ(s.size(), 48);
  EXPECT_EQ(s.class_names[0], "idle");
  EXPECT_EQ(s.class_names[1], "body_normal");
  EXPECT_EQ(s.trial_names, std::vector<std::string>{"s1_o1"});
  EXPECT_EQ(s.subject_names, std::vector<std::string>{"s1"});
  EXPECT_EQ(s.object_names, std::vector<std::string>{"bottle"});
  EXPECT_FALSE(s.has_images());
  int valid = 0;
  for (int k = 0; k < 48; ++k) {
    const double t = k / 24.0;
    // Independent: samples nearer to frame k than to its neighbours, confidence >= 0.6.
    double sx = 0, sy = 0;
    int n = 0;
    for (const auto& g : f.gaze) {
      if (g.confidence < 0.6) continue;
      if (g.time_s >= t - 1 / 48.0 && g.time_s < t + 1 / 48.0) {
        sx += g.x;
        sy += g.y;
        ++n;
      }
    }
    const bool has_box = k < 10 || k > 12;
    ASSERT_GT(n, 0);
    EXPECT_EQ(s.gaze_valid[k], has_box ? 1 : 0) << k;
    if (has_box) {
      ++valid;
      EXPECT_NEAR(s.gaze_rel(k, 0), sx / n * 160 - 70, 1e-3) << k;
      EXPECT_NEAR(s.gaze_rel(k, 1), sy / n * 120 - 30, 1e-3) << k;
    }
    const bool in_grasp = t >= 0.5 - 1e-9 && t <= 1.5 + 1e-9;  // frames 12..36
    EXPECT_EQ(s.label[k], in_grasp ? 1 : 0) << k;
    EXPECT_EQ(s.touch_frame[k], in_grasp ? 24 : -1) << k;
    EXPECT_EQ(s.frame_index[k], k);
    EXPECT_NEAR(s.time_s[k], t, 1e-9);
  }
  EXPECT_EQ(sum.gaze_valid_frames, valid);
  EXPECT_EQ(sum.grasp_frames, 25);
  // Holding the last box for 3 frames fills the gap (frames 10..12 reuse frame 9's box).
  o.box_hold_frames = 3;
  const io::GraspSamples held = PrepareGraspSamples(f.built.descriptor, o);
  for (int k = 10; k <= 12; ++k) EXPECT_EQ(held.gaze_valid[k], 1);
}

TEST(Prepare, FramesAndHandCropsMatchIndependentComputation) {
  Fixture f;
  // Segmenter trained on three frames' truth masks (written by the builder).
  std::vector<Image> frames, masks;
  for (int k : {0, 20, 40}) {
    cv::Mat rgb;
    cv::cvtColor(f.built.frames_bgr[static_cast<std::size_t>(k)], rgb, cv::COLOR_BGR2RGB);
    Image im{160, 120, 3, std::vector<std::uint8_t>(rgb.data, rgb.data + rgb.total() * 3)};
    frames.push_back(im);
    masks.push_back(ReadMask(f.built.dir / "truth" / "masks" / fmt::format("{:06d}.png", k)));
  }
  HandSegmenter::Train(frames, masks).Save(f.tmp / "seg.yml");
  PrepareOptions o;
  o.image_size_px = 32;
  o.crop_size_px = 24;
  o.crop_fraction = 0.5;
  o.segmenter = f.tmp / "seg.yml";
  PrepareSummary sum;
  const io::GraspSamples s = PrepareGraspSamples(f.built.descriptor, o, &sum);
  ASSERT_TRUE(s.has_images());
  ASSERT_TRUE(s.has_crops());
  EXPECT_EQ(s.image_width, 32);
  EXPECT_EQ(s.crop_width, 24);
  EXPECT_EQ(sum.crops_without_hand, 0);
  cv::VideoCapture cap((f.built.dir / "world.avi").string());
  double crop_diff = 0;
  for (int k = 0; k < 48; ++k) {
    cv::Mat bgr, small, rgb;
    ASSERT_TRUE(cap.read(bgr));
    cv::resize(bgr, small, cv::Size(32, 32), 0, 0, cv::INTER_AREA);
    cv::cvtColor(small, rgb, cv::COLOR_BGR2RGB);
    const std::uint8_t* stored = s.image.data() + static_cast<std::size_t>(k) * 32 * 32 * 3;
    ASSERT_TRUE(std::equal(stored, stored + 32 * 32 * 3, rgb.data)) << "frame " << k;
    // Crop around the TRUE mask's centroid: 60 px square (0.5 x 120), resized to 24.
    const cv::Moments m = cv::moments(f.built.masks[static_cast<std::size_t>(k)], true);
    const int x0 = std::clamp(static_cast<int>(std::lround(m.m10 / m.m00 - 30)), 0, 100);
    const int y0 = std::clamp(static_cast<int>(std::lround(m.m01 / m.m00 - 30)), 0, 60);
    cv::Mat crop, crop_rgb;
    cv::resize(bgr(cv::Rect(x0, y0, 60, 60)), crop, cv::Size(24, 24), 0, 0, cv::INTER_AREA);
    cv::cvtColor(crop, crop_rgb, cv::COLOR_BGR2RGB);
    const std::uint8_t* c = s.hand_crop.data() + static_cast<std::size_t>(k) * 24 * 24 * 3;
    double d = 0;
    for (int i = 0; i < 24 * 24 * 3; ++i) d += std::abs(static_cast<int>(c[i]) - crop_rgb.data[i]);
    crop_diff = std::max(crop_diff, d / (24 * 24 * 3));
  }
  // Segmented and true centroids differ by a pixel or so; a wrong centre (e.g. the
  // frame centre) differs by tens of grey levels on these frames.
  EXPECT_LT(crop_diff, 6.0);
  std::printf("worst mean |crop - truth-centred crop|: %.2f grey levels\n", crop_diff);
  // Written and read back through the io format.
  io::WriteGraspSamples(f.tmp / "samples.h5", s);
  const io::GraspSamples back = io::ReadGraspSamples(f.tmp / "samples.h5");
  EXPECT_EQ(back.image, s.image);
  EXPECT_EQ(back.hand_crop, s.hand_crop);
  EXPECT_EQ(back.label, s.label);
}

std::string ErrorOf(const std::function<void()>& fn) {
  try {
    fn();
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

TEST(Prepare, MalformedInputsNameFileAndRecord) {
  testing::TempDir tmp;
  test::SceneSpec scene;
  scene.num_frames = 24;
  PrepareOptions o;
  o.images = false;
  auto build = [&](const std::string& name, std::vector<test::GazeScriptSample> gaze,
                   std::vector<test::AnnotationSpec> ann = {{"body_normal", 0.2, 0.5, 0.8}}) {
    return test::BuildRecording(tmp / name, scene, gaze, ann, "t", [](int) { return true; }, false).descriptor;
  };
  auto gaze = RampGaze(0.99);
  // Gaze outside the frame (x > 1) at a known row.
  auto outside = gaze;
  outside[7].x = 1.3;
  const fs::path outside_rec = build("outside", outside);
  // Default: the sample is invalidated (real trackers report such samples) and the run succeeds.
  EXPECT_EQ(PrepareGraspSamples(outside_rec, o).size(), 24);
  PrepareOptions strict = o;
  strict.load.out_of_frame = io::OutOfFramePolicy::kError;
  std::string e = ErrorOf([&] { PrepareGraspSamples(outside_rec, strict); });
  EXPECT_NE(e.find("gaze_positions.csv"), std::string::npos) << e;
  EXPECT_NE(e.find("9"), std::string::npos) << e;  // line 9 = header + 8th sample
  // All-zero confidence.
  auto zero = gaze;
  for (auto& g : zero) g.confidence = 0;
  e = ErrorOf([&] { PrepareGraspSamples(build("zero", zero), o); });
  EXPECT_NE(e.find("gaze_positions.csv"), std::string::npos) << e;
  EXPECT_NE(e.find("valid"), std::string::npos) << e;
  // Video (1 s) shorter than the gaze log (3 s).
  e = ErrorOf([&] { PrepareGraspSamples(build("short_video", RampGaze(2.99)), o); });
  EXPECT_NE(e.find("world.avi"), std::string::npos) << e;
  EXPECT_NE(e.find("frame 24"), std::string::npos) << e;
  // Annotation past the recording's end.
  e = ErrorOf([&] { PrepareGraspSamples(build("late", gaze, {{"body_normal", 0.5, 0.9, 1.6}}), o); });
  EXPECT_NE(e.find("annotations.csv"), std::string::npos) << e;
  EXPECT_NE(e.find("line 2"), std::string::npos) << e;
  // A missing column in the annotations.
  const fs::path d = build("nocol", gaze);
  testing::WriteText(d.parent_path() / "annotations.csv", "trial,grasp,begin_s,end_s\nt,body_normal,0.1,0.5\n");
  e = ErrorOf([&] { PrepareGraspSamples(d, o); });
  EXPECT_NE(e.find("annotations.csv"), std::string::npos) << e;
  // A missing gaze column.
  const fs::path d2 = build("nogaze", gaze);
  testing::WriteText(d2.parent_path() / "gaze_positions.csv", "gaze_timestamp,confidence,norm_pos_x\n0.1,1,0.5\n");
  e = ErrorOf([&] { PrepareGraspSamples(d2, o); });
  EXPECT_NE(e.find("norm_pos_y"), std::string::npos) << e;
  // An unreadable video.
  const fs::path d3 = build("badvideo", gaze);
  testing::WriteText(d3.parent_path() / "world.avi", "not a video");
  e = ErrorOf([&] { PrepareGraspSamples(d3, o); });
  EXPECT_NE(e.find("world.avi"), std::string::npos) << e;
  // Unknown descriptor key.
  testing::WriteText(tmp / "bad.toml", "video = \"a.avi\"\ngaze = \"g.csv\"\nannotations = \"a.csv\"\nvidoe_fps = 3\n");
  EXPECT_THROW(ReadGraspRecordingDescriptor(tmp / "bad.toml"), ConfigError);
  EXPECT_THROW(PrepareGraspSamples(tmp / "missing" / "recording.toml", o), IoError);
  PrepareOptions bad = o;
  bad.image_size_px = 2;
  EXPECT_THROW(PrepareGraspSamples(d, bad), ConfigError);
}

TEST(Prepare, VideoTimestampsFileAndCountMismatch) {
  Fixture f;
  // Frame times from a text timestamps file (offset clock): gaze shifted by 100 s.
  std::string ts = "timestamp\n";
  for (int k = 0; k < 48; ++k) ts += fmt::format("{:.6f}\n", 100 + k / 24.0);
  testing::WriteText(f.built.dir / "world_timestamps.txt", ts);
  auto shifted = f.gaze;
  for (auto& g : shifted) g.time_s += 100;
  testing::WriteText(f.built.dir / "gaze_positions.csv", test::PupilCsv(shifted));
  std::string toml = testing::ReadText(f.built.descriptor);
  toml.replace(toml.find("video = \"world.avi\""), 19, "[video]\nfile = \"world.avi\"\ntimestamps = \"world_timestamps.txt\"\n[rest]");
  // Keep the remaining top-level keys top-level: move the [video] table to the end.
  toml = testing::ReadText(f.built.descriptor);
  toml.replace(toml.find("video = \"world.avi\"\n"), 20, "");
  toml.replace(toml.find("[hand_masks]"), 12, "[video]\nfile = \"world.avi\"\ntimestamps = \"world_timestamps.txt\"\n[hand_masks]");
  testing::WriteText(f.built.descriptor, toml);
  PrepareOptions o;
  o.images = false;
  const io::GraspSamples s = PrepareGraspSamples(f.built.descriptor, o);
  ASSERT_EQ(s.size(), 48);
  EXPECT_NEAR(s.time_s[47], 47 / 24.0, 1e-6);  // video time
  EXPECT_EQ(s.label[12], 1);
  EXPECT_EQ(s.label[11], 0);
  EXPECT_NEAR(s.gaze_rel(30, 0), io::NormToPixels(Eigen::Vector2d(0.2 + 0.2 * 1.25, 0.5), {160, 120}).x() - 70, 1.0);
  // One timestamp short of the video: the error names the video and the frame.
  ts = "timestamp\n";
  for (int k = 0; k < 47; ++k) ts += fmt::format("{:.6f}\n", 100 + k / 24.0);
  testing::WriteText(f.built.dir / "world_timestamps.txt", ts);
  const std::string e = ErrorOf([&] { PrepareGraspSamples(f.built.descriptor, o); });
  EXPECT_NE(e.find("world.avi"), std::string::npos) << e;
  EXPECT_NE(e.find("frame 47"), std::string::npos) << e;
}

// --- VR ---

std::string LeapJson(int frames, double fps) {
  std::string s = R"({"name":"vr","frames":[)";
  for (int k = 0; k < frames; ++k) {
    const double t_us = 5e6 + k * 1e6 / fps, x = 10.0 * k;
    s += fmt::format(
        R"({}{{"id":{},"timestamp":{:.0f},"hands":[{{"id":1,"type":"right","palmPosition":[{},200,0],"palmNormal":[0,-1,0],"direction":[0,0,-1]}}],"pointables":[)",
        k ? "," : "", k + 1, t_us, x);
    for (int f = 0; f < 5; ++f)
      s += fmt::format(R"({}{{"id":{},"handId":1,"type":{},"tipPosition":[{},{},-80],"mcpPosition":[{},200,-40]}})",
                       f ? "," : "", 10 + f, f, x + 20 * f - 40, 200 - f, x + 15 * f - 30);
    s += "]}";
  }
  return s + "]}";
}

TEST(Prepare, VrRowsCarryTheLeapVectorAndGazePoint) {
  testing::TempDir tmp;
  testing::WriteText(tmp / "leap.json", LeapJson(90, 90));  // 1 s at 90 Hz
  std::string g = "time_s,x_mm,y_mm,z_mm,confidence\n";
  for (int k = 0; k < 120; ++k)
    g += fmt::format("{:.6f},{},{},{},{}\n", 5 + k / 120.0, k, 2 * k, -300, k >= 60 && k < 72 ? 0.1 : 0.95);
  testing::WriteText(tmp / "gaze3d.csv", g);
  testing::WriteText(tmp / "ann.csv", "trial,grasp,begin_s,touch_s,end_s\nvr1,neck_normal,0.3,0.5,0.7\n");
  VrRecordingInput in{tmp / "leap.json", tmp / "gaze3d.csv", tmp / "ann.csv", "vr1", "s1", "bottle", {}};
  const io::GraspSamples s = PrepareVrSamples(in, {});
  ASSERT_TRUE(s.has_vr());
  EXPECT_FALSE(s.has_images());
  // 30 rows/s over 0..0.989 s: rows 0..29; gaze confidence < 0.6 for 0.5..0.6 s removes
  // the rows whose nearest usable gaze is more than half a row (16.7 ms) away: t = 0.5333, 0.5667.
  std::vector<int> idx(s.frame_index.begin(), s.frame_index.end());
  EXPECT_EQ(std::count(idx.begin(), idx.end(), 16), 0);
  EXPECT_EQ(std::count(idx.begin(), idx.end(), 17), 0);
  EXPECT_EQ(s.size(), 28);
  for (Eigen::Index r = 0; r < s.size(); ++r) {
    const int k = s.frame_index[static_cast<std::size_t>(r)];
    const double t = k / 30.0;
    // Leap frame nearest to t (90 Hz) -> palm x = 10 * round(90 t) mm; wrist derived.
    const double palm_x = 10.0 * std::round(90 * t);
    EXPECT_NEAR(s.vr_hand(r, 3), palm_x, 1e-3) << k;
    EXPECT_NEAR(s.vr_hand(r, 4), 200, 1e-3);
    EXPECT_NEAR(s.vr_hand(r, 7), 199, 1e-3);  // palm + 1 mm * normal (0,-1,0)
    EXPECT_NEAR(s.vr_hand(r, 9), palm_x - 40, 1e-3);  // thumb tip x
    EXPECT_NEAR(s.vr_gaze(r, 2), -300, 1e-3);
    EXPECT_NEAR(s.vr_gaze(r, 0), std::round(120 * t), 1.0) << k;
    const bool grasp = t >= 0.3 - 1e-9 && t <= 0.7 + 1e-9;
    EXPECT_EQ(s.label[static_cast<std::size_t>(r)], grasp ? 3 : 0) << k;
    EXPECT_EQ(s.touch_frame[static_cast<std::size_t>(r)], grasp ? 15 : -1);
  }
  testing::WriteText(tmp / "bad3d.csv", "time_s,x_mm,y_mm\n0,1,2\n");
  in.gaze3d = tmp / "bad3d.csv";
  EXPECT_THROW(PrepareVrSamples(in, {}), InputError);
}

TEST(Prepare, VrRejectedGraspsAreLeftOut) {
  testing::TempDir tmp;
  testing::WriteText(tmp / "leap.json", LeapJson(180, 90));  // 2 s at 90 Hz
  std::string g = "time_s,x_mm,y_mm,z_mm,confidence\n";
  for (int k = 0; k < 240; ++k) g += fmt::format("{:.6f},{},{},{},0.95\n", 5 + k / 120.0, k, 2 * k, -300);
  testing::WriteText(tmp / "gaze3d.csv", g);
  // Rows at 30 Hz: grasp 1 (kept) covers rows 6..15 (0.2..0.5 s), grasp 2 (rejected) rows 30..45.
  testing::WriteText(tmp / "ann.csv",
                     "trial,grasp,begin_s,touch_s,end_s,reject\n"
                     "vr1,neck_normal,0.2,0.3,0.5,\n"
                     "vr1,top_precision,1.0,1.2,1.5,wrong_grasp\n");
  VrRecordingInput in{tmp / "leap.json", tmp / "gaze3d.csv", tmp / "ann.csv", "vr1", "s1", "bottle", {}};
  PrepareSummary sum;
  const io::GraspSamples s = PrepareVrSamples(in, {}, &sum);
  EXPECT_EQ(sum.rejected_grasps, 1);
  EXPECT_EQ(sum.rejected_rows, 16);
  EXPECT_EQ(s.size(), 60 - 16);
  for (std::size_t r = 0; r < s.label.size(); ++r) {
    const int k = s.frame_index[r];
    EXPECT_FALSE(k >= 30 && k <= 45) << "row " << k << " of the rejected grasp was kept";
    EXPECT_EQ(s.label[r], k >= 6 && k <= 15 ? 3 : 0) << k;
  }
  EXPECT_EQ(std::count(s.label.begin(), s.label.end(), 4), 0);
}

}  // namespace HANDPOSE_TEST_FILE_ID
}  // namespace
}  // namespace handpose::gaze
