// handpose-synth grasp --experiment stick|tasks|vr at small scales: class/subject/object
// counts, the files read back with the io readers, VR tracking glitches visible in the Leap
// export, and the real binary's exit codes.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include <nlohmann/json.hpp>

#include "handpose/io/annotations.hpp"
#include "handpose/eyetracking/gaze.hpp"
#include "handpose/io/h5_file.hpp"
#include "handpose/mocap/leap.hpp"
#include "handpose/synth/grasp.hpp"
#include "handpose/synth/grasp_writers.hpp"
#include "testing/testing.hpp"

namespace handpose {
namespace {
namespace HANDPOSE_TEST_FILE_ID {

namespace fs = std::filesystem;

synth::GraspResult Simulate(synth::GraspExperiment e, const fs::path& out, double scale, const fs::path& params = {}) {
  synth::GraspOptions o;
  o.experiment = e;
  o.scale = scale;
  o.seed = 4;
  o.frame_width_px = 96;
  o.frame_height_px = 72;
  o.params = params;
  return synth::SimulateGrasp(o, out, Provenance{});
}

io::AnnotationReadOptions Names(const synth::GraspResult& r) {
  io::AnnotationReadOptions o;
  o.grasp_names.assign(r.class_names.begin() + 1, r.class_names.end());
  return o;
}

// CSV columns by header name (the files are ours; a plain split is enough).
std::vector<std::map<std::string, std::string>> ReadCsv(const fs::path& p) {
  std::ifstream in(p);
  std::string line;
  std::getline(in, line);
  std::vector<std::string> header;
  for (std::stringstream ss(line); std::getline(ss, line, ',');) header.push_back(line);
  std::vector<std::map<std::string, std::string>> rows;
  while (std::getline(in, line)) {
    std::map<std::string, std::string> row;
    std::stringstream ss(line);
    std::string cell;
    for (std::size_t i = 0; i < header.size(); ++i) {
      std::getline(ss, cell, ',');
      row[header[i]] = cell;
    }
    rows.push_back(row);
  }
  return rows;
}

TEST(GraspStick, FiveLocationsSameGrasp) {
  testing::TempDir dir;
  const auto r = Simulate(synth::GraspExperiment::kStick, dir.path(), 0.08);  // 2 sets of 5 locations
  ASSERT_EQ(r.class_names.size(), 6u);
  EXPECT_EQ(r.class_names[1], "location_1");
  ASSERT_EQ(r.recordings.size(), 2u);  // one per subject
  std::map<std::string, int> per_class;
  for (const auto& rec : r.recordings) {
    EXPECT_EQ(rec.objects, std::vector<std::string>{"stick"});
    for (const auto& a : io::ReadGraspAnnotations(dir.path() / rec.name / "annotations.csv", Names(r)).items) ++per_class[a.grasp_name];
    EXPECT_EQ(synth::ProbeVideo(dir.path() / rec.name / "world.avi").frames, rec.frames);
    const auto boxes = io::ReadObjectBoxes(dir.path() / rec.name / "boxes.csv");
    EXPECT_EQ(boxes.boxes.front().object, "stick");
  }
  for (std::size_t c = 1; c < r.class_names.size(); ++c) EXPECT_EQ(per_class[r.class_names[c]], 2) << r.class_names[c];
  // Gaze goes to the grasp location: the true gaze targets of different locations differ
  // along the stick (object x) by about the mark spacing.
  io::H5Reader t(dir.path() / "truth" / (r.recordings.front().name + ".h5"), synth::kGraspTruthFormat, 1);
  const auto cls = t.ReadVector<std::int32_t>("trials/annotated_class");
  const auto pt = t.ReadArray<double>("trials/gaze_point_object_cm");
  for (std::size_t i = 0; i < cls.size(); ++i) EXPECT_NEAR(pt.data[3 * i], -24.0 + 12.0 * (cls[i] - 1), 4.0) << i;
}

TEST(GraspTasks, VariantsAnnotatedFamiliesInTruthAndTaskDrivenGaze) {
  testing::TempDir dir;
  const auto r = Simulate(synth::GraspExperiment::kTasks, dir.path(), 0.02);
  // The labeller names the 39 fine variants (thesis §6.8.2); the families are truth only.
  ASSERT_EQ(r.class_names.size(), 40u);
  EXPECT_EQ(r.class_names[0], "idle");
  std::set<std::string> groups, variants;
  int on_grasp = 0, trials = 0, task_regions = 0;
  for (const auto& rec : r.recordings) {
    EXPECT_EQ(rec.objects.size(), 6u);  // six bottles in the scene
    const fs::path a = dir.path() / rec.name / "annotations.csv";
    io::H5Reader t(dir.path() / "truth" / (rec.name + ".h5"), synth::kGraspTruthFormat, 1);
    const auto names = t.ReadStrings("classes/name"), family = t.ReadStrings("classes/group");
    ASSERT_EQ(names.size(), 39u);
    ASSERT_EQ(family.size(), 39u);
    EXPECT_EQ(std::set<std::string>(family.begin(), family.end()), (std::set<std::string>{"body", "top", "lying", "backhand"}));
    for (const auto& item : io::ReadGraspAnnotations(a, Names(r)).items) {
      variants.insert(item.grasp_name);
      const auto at = std::find(names.begin(), names.end(), item.grasp_name);
      ASSERT_NE(at, names.end()) << item.grasp_name;
      groups.insert(family[static_cast<std::size_t>(at - names.begin())]);
    }
    for (const auto& row : ReadCsv(a)) EXPECT_EQ(row.count("variant"), 0u);  // no family hint in the recording
    EXPECT_EQ(testing::ReadText(dir.path() / rec.name / "recording.toml").find("grasp variant"), std::string::npos);
    for (int g : t.ReadVector<std::int32_t>("trials/gaze_on_grasp")) on_grasp += g, ++trials;
    for (const auto& region : t.ReadStrings("trials/gaze_region")) task_regions += region.rfind("task_", 0) == 0;
    const auto boxes = io::ReadObjectBoxes(dir.path() / rec.name / "boxes.csv");
    std::set<std::string> boxed;
    for (const auto& b : boxes.boxes) boxed.insert(b.object);
    EXPECT_GE(boxed.size(), 5u);
  }
  EXPECT_EQ(groups.size(), 4u);
  EXPECT_GT(variants.size(), 4u);  // many variants, four groups
  ASSERT_GT(trials, 10);
  // Gaze often goes to task locations instead of the grasp site (§6.8.2), and the truth's
  // region names say so for exactly those trials.
  EXPECT_GE(trials - on_grasp, trials / 3);
  EXPECT_EQ(task_regions, trials - on_grasp);
}

TEST(GraspVr, LeapAndGazeReadBackAnd24DVector) {
  testing::TempDir dir;
  const auto r = Simulate(synth::GraspExperiment::kVr, dir.path(), 0.0107);  // 4 sets
  ASSERT_EQ(r.recordings.size(), 4u);
  std::set<std::string> subjects;
  for (const auto& rec : r.recordings) {
    subjects.insert(rec.subject);
    const fs::path d = dir.path() / rec.name;
    EXPECT_FALSE(fs::exists(d / "world.avi"));
    const io::LeapRecording leap = io::ReadLeapRecording(d / "leap.json");
    ASSERT_EQ(static_cast<std::int64_t>(leap.frames.size()), rec.frames);
    EXPECT_NEAR((leap.frames[30].time_s - leap.frames[0].time_s), 1.0, 1e-3);  // 30 fps
    int with_vector = 0;
    for (const auto& f : leap.frames) {
      const auto v = io::Leap24DVector(f);
      if (!v) continue;
      ++with_vector;
      const Eigen::Vector3d wrist((*v)[0], (*v)[1], (*v)[2]), palm((*v)[3], (*v)[4], (*v)[5]);
      EXPECT_GT((palm - wrist).norm(), 20.0);  // a hand, in mm
      EXPECT_LT((palm - wrist).norm(), 60.0);
      for (int k = 0; k < 5; ++k) {
        const Eigen::Vector3d tip((*v)[9 + 3 * k], (*v)[10 + 3 * k], (*v)[11 + 3 * k]);
        EXPECT_LT((tip - palm).norm(), 200.0);
      }
    }
    EXPECT_GT(with_vector, static_cast<int>(0.8 * static_cast<double>(rec.frames)));
    const auto gaze = ReadCsv(d / "gaze.csv");
    ASSERT_GT(gaze.size(), 100u);
    const double rate = static_cast<double>(gaze.size() - 1) /
                        (std::stod(gaze.back().at("time_s")) - std::stod(gaze.front().at("time_s")));
    EXPECT_NEAR(rate, 120.0, 2.0);
    // 2-D columns through the io generic CSV reader.
    io::GazeCsvMapping m;
    m.time_column = "time_s";
    m.x_column = "x_norm";
    m.y_column = "y_norm";
    m.confidence_column = "confidence";
    m.valid_column = "valid";
    EXPECT_EQ(io::ReadGazeCsv(d / "gaze.csv", m).samples.size(), gaze.size());
    const auto ann = io::ReadGraspAnnotations(d / "annotations.csv", Names(r));
    EXPECT_EQ(ann.items.size(), 5u);
  }
  EXPECT_EQ(subjects.size(), 4u);
}

TEST(GraspVr, OrientationJumpsAreInTheLeapDataAndRejected) {
  testing::TempDir dir;
  std::string text = testing::ReadText(testing::SourceDir() / "configs" / "synth" / "grasp-vr.toml");
  for (const char* k : {"retry_prob = 0.04", "wrong_grasp_prob = 0.02", "reset_glitch_prob = 0.01"}) {
    const std::string key(k);
    text.replace(text.find(key), key.size(), key.substr(0, key.find('=')) + "= 0.0");
  }
  text.replace(text.find("orientation_jump_prob = 0.03"), 28, "orientation_jump_prob = 1.0");
  testing::WriteText(dir / "vr.toml", text);
  const auto r = Simulate(synth::GraspExperiment::kVr, dir.path() / "out", 0.0027, dir / "vr.toml");  // 1 set
  const fs::path d = dir.path() / "out" / r.recordings.front().name;
  const auto rows = ReadCsv(d / "annotations.csv");
  const io::LeapRecording leap = io::ReadLeapRecording(d / "leap.json");
  ASSERT_EQ(rows.size(), 5u);
  for (const auto& row : rows) {
    EXPECT_EQ(row.at("reject"), "orientation_jump");
    // Independent detection: the palm normal turns by more than 45 deg between two frames.
    const int b = std::stoi(row.at("begin_frame")), t = std::stoi(row.at("touch_frame"));
    double max_turn = 0;
    for (int k = b + 1; k <= t; ++k) {
      const auto& f0 = leap.frames[static_cast<std::size_t>(k - 1)];
      const auto& f1 = leap.frames[static_cast<std::size_t>(k)];
      if (f0.hands.empty() || f1.hands.empty()) continue;
      const double c = f0.hands[0].palm_normal->dot(*f1.hands[0].palm_normal);
      max_turn = std::max(max_turn, std::acos(std::clamp(c, -1.0, 1.0)) * 180 / M_PI);
    }
    EXPECT_GT(max_turn, 45.0) << "trial " << row.at("index");
  }
}

TEST(GraspCli, RealBinaryExitCodes) {
  testing::TempDir dir;
  const auto ok = testing::RunApp("handpose-synth", {"grasp", "--experiment", "stick", "--out", (dir / "s").string(),
                                                     "--scale", "0.04", "--width", "64", "--height", "48", "--json", "--quiet"});
  ASSERT_EQ(ok.exit_code, 0) << ok.err;
  const auto j = nlohmann::json::parse(ok.out);
  EXPECT_TRUE(j["ok"].get<bool>());
  EXPECT_EQ(j["experiment"], "stick");
  EXPECT_GT(j["frames"].get<int>(), 100);
  EXPECT_TRUE(fs::exists(dir / "s" / "experiment.toml"));
  const auto bad = testing::RunApp("handpose-synth", {"grasp", "--experiment", "bottle", "--out", (dir / "x").string()});
  EXPECT_EQ(bad.exit_code, 2);
  EXPECT_NE(bad.err.find("bottle"), std::string::npos) << bad.err;
  EXPECT_EQ(testing::RunApp("handpose-synth", {"grasp", "--experiment", "vr"}).exit_code, 2);  // no --out
}

}  // namespace HANDPOSE_TEST_FILE_ID
}  // namespace
}  // namespace handpose
