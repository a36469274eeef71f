// handpose-fit and handpose-crossval estimation as real processes: success with --json and
// the documented outputs, and exit codes / one-line messages for a missing file, a file
// of the wrong kind and bad options. The sessions come from the test generator.
#include <cmath>
#include <fstream>
#include <sstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "handpose/estimation/session_file.hpp"
#include "handpose/io/h5_file.hpp"
#include "handpose/report/figure.hpp"
#include "synthetic_session.hpp"
#include "testing/testing.hpp"

namespace handpose::estimation {
namespace {
namespace HANDPOSE_TEST_FILE_ID {

using testing::RunApp;

class Cli : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    tmp_ = new testing::TempDir();
    const auto model = test::LoadHand(testing::SourceDir());
    test::SyntheticOptions o;
    o.trials = 10;
    o.frames_per_trial = 30;
    WriteSession(*tmp_ / "train.h5", test::MakeSyntheticSession(model, o), Provenance{});
    o.trials = 20;  // every finger combination twice, so leaving one trial out keeps it in training
    o.frames_per_trial = 12;
    WriteSession(*tmp_ / "train20.h5", test::MakeSyntheticSession(model, o), Provenance{});
    o.trials = 4;
    o.frames_per_trial = 30;
    o.seed = 7;
    WriteSession(*tmp_ / "test.h5", test::MakeSyntheticSession(model, o), Provenance{});
    io::H5Writer w(*tmp_ / "foreign.h5", "handpose.grasp_samples", 1);
    w.Commit();
  }
  static void TearDownTestSuite() { delete tmp_; }
  static std::string P(const std::string& leaf) { return (*tmp_ / leaf).string(); }
  static std::string Hand() { return (testing::SourceDir() / "configs/hand/default-48dof.toml").string(); }
  static testing::TempDir* tmp_;
};
testing::TempDir* Cli::tmp_ = nullptr;

void ExpectOneLineError(const testing::ProcessResult& r, const std::string& needle) {
  EXPECT_NE(r.err.find("error: "), std::string::npos) << r.err;
  EXPECT_NE(r.err.find(needle), std::string::npos) << r.err;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
}

TEST_F(Cli, FitWritesAModel) {
  const auto r = RunApp("handpose-fit", {"--data", P("train.h5"), "--encoding", "quadratic", "--out", P("m.h5"), "--json",
                                         "--quiet"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_TRUE(j["ok"].get<bool>());
  EXPECT_EQ(j["num_features"], 136);
  EXPECT_LT(j["numerical_rank"].get<int>(), 136);
  EXPECT_GT(j["numerical_rank"].get<int>(), 10);
  EXPECT_EQ(j["outputs"]["model"], P("m.h5"));
  const io::H5Reader model(P("m.h5"), "handpose.estimation_model", 1);
  EXPECT_EQ(model.ReadAttrString("/", "encoding"), "quadratic");
  EXPECT_EQ(model.ReadProvenance().tool, "handpose-fit");
  EXPECT_EQ(model.ReadProvenance().inputs.size(), 1u);
  // Linear with a ridge and cubic with the hand model also work.
  EXPECT_EQ(RunApp("handpose-fit", {"--data", P("train.h5"), "--encoding", "linear", "--ridge", "0.5", "--out",
                                    P("l.h5"), "--quiet"}).exit_code, 0);
  EXPECT_EQ(RunApp("handpose-fit", {"--data", P("train.h5"), "--encoding", "cubic", "--hand-model", Hand(), "--out",
                                    P("c.h5"), "--quiet"}).exit_code, 0);
}

TEST_F(Cli, FitErrors) {
  auto r = RunApp("handpose-fit", {"--data", P("nope.h5"), "--out", P("x.h5")});
  EXPECT_EQ(r.exit_code, 2);
  ExpectOneLineError(r, "nope.h5");
  r = RunApp("handpose-fit", {"--data", P("foreign.h5"), "--out", P("x.h5")});
  EXPECT_EQ(r.exit_code, 1);
  ExpectOneLineError(r, "handpose.session");
  r = RunApp("handpose-fit", {"--data", P("train.h5"), "--encoding", "quartic", "--out", P("x.h5")});
  EXPECT_EQ(r.exit_code, 2);
  ExpectOneLineError(r, "quartic");
  r = RunApp("handpose-fit", {"--data", P("train.h5"), "--ridge", "1", "--robust", "huber", "--out", P("x.h5")});
  EXPECT_EQ(r.exit_code, 2);
  ExpectOneLineError(r, "ridge");
  EXPECT_FALSE(std::filesystem::exists(P("x.h5")));
}

TEST_F(Cli, CrossvalWritesTheReport) {
  const std::string dir = P("report");
  const auto r = RunApp("handpose-crossval", {"estimation", "--train", P("train.h5"), "--test", P("test.h5"), "--report",
                                              dir, "--hand-model", Hand(), "--timing-repeats", "3", "--trace-iterations",
                                              "40", "--trace-frames", "20", "--json", "--quiet"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto summary = nlohmann::json::parse(r.out);
  EXPECT_GT(summary["evaluated_frames"].get<int>(), 50);
  std::ifstream in(dir + "/results.json");
  const auto j = nlohmann::json::parse(in);
  for (const char* m : {"linear", "quadratic", "cubic", "nn", "pcb_ik", "ceres_ik"}) {
    ASSERT_TRUE(j.contains(m)) << m;
    const double mean = j[m]["labels_given"]["joint_angle_deg"]["mean"].get<double>();
    EXPECT_GT(mean, 0.0) << m;
    // Degrees, not radians; the cubic (816 features from 300 frames) may extrapolate wildly.
    if (std::string(m) != "cubic") {
      EXPECT_LT(mean, 60.0) << m;
    }
    EXPECT_TRUE(std::isfinite(mean)) << m;
    EXPECT_TRUE(j[m]["labels_estimated"]["labelling_accuracy"].contains("5_fingers")) << m;
    EXPECT_GT(j[m]["labels_given"]["time_per_pose_ms"]["median"].get<double>(), 0.0) << m;
  }
  EXPECT_EQ(j["provenance"]["tool"], "handpose-crossval estimation");
  EXPECT_EQ(j["thesis"]["quadratic"]["labels_given"]["joint_angle_deg"]["mean"], 8.3840);
  EXPECT_EQ(j["findings"].size(), 5u);
  for (const char* m : {"linear", "quadratic", "cubic"}) {
    const auto& h = j[m]["training_holdout"];
    EXPECT_GT(h["holdout_frames"].get<int>(), 0) << m;
    EXPECT_GT(h["joint_angle_deg"]["mean"].get<double>(), 0.0) << m;
  }
  EXPECT_FALSE(j["nn"].contains("training_holdout"));
  // Every evaluated frame falls into one row of the per-combination table.
  const std::string combos = testing::ReadText(dir + "/table_combinations.csv");
  int rows_total = 0;
  {
    std::istringstream lines(combos);
    std::string line;
    std::getline(lines, line);  // header
    while (std::getline(lines, line)) {
      std::istringstream cells(line);
      std::string name, train_frames, test_frames;
      std::getline(cells, name, ',');
      std::getline(cells, train_frames, ',');
      std::getline(cells, test_frames, ',');
      EXPECT_GT(std::stoi(train_frames), 0) << line;
      rows_total += std::stoi(test_frames);
    }
  }
  EXPECT_EQ(rows_total, summary["evaluated_frames"].get<int>());
  for (const char* stem : {"table_4_1a", "table_4_1b", "table_4_2", "table_4_3", "table_smoothness", "table_combinations"})
    for (const char* ext : {".md", ".csv", ".tex"})
      EXPECT_TRUE(std::filesystem::exists(dir + "/" + stem + ext)) << stem << ext;
  for (const char* fig : {"fig-4-6-wrist-yaw", "fig-4-3-pcb-wrist", "fig-4-3-pcb-angle", "fig-smoothness"}) {
    EXPECT_TRUE(report::ReadPngInfo(dir + "/" + fig + ".png").valid) << fig;
    EXPECT_TRUE(std::filesystem::exists(dir + "/" + fig + ".svg")) << fig;
  }
  const std::string md = testing::ReadText(dir + "/report.md");
  EXPECT_NE(md.find("Table 4.1a"), std::string::npos);
  EXPECT_NE(md.find("2.3664"), std::string::npos);  // the thesis's quadratic distance, side by side
  // Each finding's verdict in report.md is the one results.json records (a search for the
  // word alone would also match "NOT REPRODUCED").
  ASSERT_FALSE(j["findings"].empty());
  for (const auto& f : j["findings"]) {
    const std::string verdict = f["reproduced"].is_null() ? "NOT EVALUATED" : f["reproduced"].get<bool>() ? "REPRODUCED" : "NOT REPRODUCED";
    const std::string line = "- **" + verdict + "** — " + f["finding"].get<std::string>();
    EXPECT_NE(md.find(line), std::string::npos) << line;
    // Only the speed claim's text quotes measured times (scripts/compare-results skips that text alone).
    EXPECT_EQ(f["timing_detail"].get<bool>(), f["finding"].get<std::string>().find("faster than PCB IK") != std::string::npos)
        << f.dump();
  }
  EXPECT_NE(md.find("### Quadratic vs linear encoding"), std::string::npos);
  // Every number of fingers without a test frame is named, not left as a silent blank.
  for (int k = 2; k <= 5; ++k) {
    const auto& acc = j["quadratic"]["labels_estimated"]["labelling_accuracy"][std::to_string(k) + "_fingers"];
    const bool named = md.find("no evaluated test frame has " + std::to_string(k) + " contacts") != std::string::npos;
    EXPECT_EQ(acc.is_null(), named) << k;
  }
}

TEST_F(Cli, CrossvalLeaveOneTrialOut) {
  const auto r = RunApp("handpose-crossval", {"estimation", "--train", P("train20.h5"), "--loto", "--report", P("loto"),
                                              "--hand-model", Hand(), "--methods", "quadratic", "nn", "--timing-repeats",
                                              "1", "--json", "--quiet"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["folds"], 20);
  EXPECT_EQ(j["evaluated_frames"].get<int>(), 20 * 12);
}

TEST_F(Cli, CrossvalErrors) {
  auto r = RunApp("handpose-crossval", {"estimation", "--train", P("nope.h5"), "--test", P("test.h5"), "--report", P("r")});
  EXPECT_EQ(r.exit_code, 2);
  ExpectOneLineError(r, "nope.h5");
  r = RunApp("handpose-crossval", {"estimation", "--train", P("train.h5"), "--test", P("test.h5"), "--loto", "--report",
                                   P("r"), "--hand-model", Hand()});
  EXPECT_EQ(r.exit_code, 2);
  ExpectOneLineError(r, "--loto");
  r = RunApp("handpose-crossval", {"estimation", "--train", P("foreign.h5"), "--test", P("test.h5"), "--report", P("r"),
                                   "--hand-model", Hand()});
  EXPECT_EQ(r.exit_code, 1);
  ExpectOneLineError(r, "handpose.session");
  r = RunApp("handpose-crossval", {"estimation", "--train", P("train.h5"), "--test", P("test.h5"), "--report", P("r"),
                                   "--methods", "magic"});
  EXPECT_EQ(r.exit_code, 2);
  ExpectOneLineError(r, "magic");
}

}  // namespace HANDPOSE_TEST_FILE_ID
}  // namespace
}  // namespace handpose::estimation
