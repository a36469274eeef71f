// Fold folders round-trip, the report of synthetic likelihoods has the numbers the metrics
// give, its tables follow the thesis layout with the thesis's values beside ours, and every
// figure renders (PNG header, size, non-trivial file).
#include <filesystem>

#include <gtest/gtest.h>

#include "handpose/core/error.hpp"
#include "handpose/core/rng.hpp"
#include "handpose/eval/fold_output.hpp"
#include "handpose/eval/grasp_report.hpp"
#include "handpose/eval/metrics.hpp"
#include "handpose/eval/splits.hpp"
#include "handpose/report/figure.hpp"
#include "synthetic_grasps.hpp"
#include "testing/testing.hpp"

namespace handpose::eval {
namespace {
namespace HANDPOSE_TEST_FILE_ID {

namespace fs = std::filesystem;
using nlohmann::json;

// Likelihoods that favour the true class with probability `skill` per frame (else a random class).
Eigen::MatrixXf NoisyLikelihoods(const io::GraspSamples& s, double skill, std::uint64_t seed) {
  Rng rng(seed);
  Eigen::MatrixXf l(s.size(), s.num_classes());
  for (Eigen::Index i = 0; i < l.rows(); ++i) {
    for (Eigen::Index c = 0; c < l.cols(); ++c) l(i, c) = static_cast<float>(rng.Uniform(0.0, 0.3));
    const int target = rng.Uniform() < skill ? s.label[static_cast<std::size_t>(i)] : rng.UniformInt(0, s.num_classes() - 1);
    l(i, target) += 1.0f;
    l.row(i) /= l.row(i).sum();
  }
  return l;
}

std::vector<FoldOutput> MakeFolds(const io::GraspSamples& s) {
  const FoldPlan plan = eval::MakeFolds(s, {.kind = SplitKind::kSubject});
  std::vector<FoldOutput> folds;
  for (std::size_t k = 0; k < plan.folds.size(); ++k) {
    FoldOutput f;
    f.name = plan.folds[k].name;
    f.index = static_cast<int>(k);
    f.test = io::SelectTrials(s, TrialMask(s, plan.folds[k].test_trials));
    f.networks = {"hand", "gaze", "combined"};
    f.likelihoods = {NoisyLikelihoods(f.test, 0.7, 10 + k), NoisyLikelihoods(f.test, 0.4, 20 + k), NoisyLikelihoods(f.test, 0.85, 30 + k)};
    folds.push_back(f);
  }
  return folds;
}

TEST(FoldOutput, RoundTripAndMarker) {
  testing::TempDir dir;
  const io::GraspSamples s = testing::SyntheticGrasps({.subjects = 2, .objects = 1});
  const auto folds = MakeFolds(s);
  EXPECT_FALSE(FoldComplete(dir / "f0"));
  EXPECT_THROW(ReadFoldOutput(dir / "f0"), InputError);
  WriteFoldOutput(dir / "f0", folds[0]);
  EXPECT_TRUE(FoldComplete(dir / "f0"));
  const FoldOutput back = ReadFoldOutput(dir / "f0");
  EXPECT_EQ(back.name, folds[0].name);
  EXPECT_EQ(back.networks, folds[0].networks);
  EXPECT_EQ(back.test.label, folds[0].test.label);
  EXPECT_EQ(back.test.trial_names, s.trial_names);
  ASSERT_EQ(back.likelihoods.size(), 3u);
  EXPECT_EQ(back.likelihoods[2], folds[0].likelihoods[2]);
  // A half-written folder (no marker) is not a finished fold.
  fs::remove(dir / "f0" / kFoldDoneMarker);
  EXPECT_FALSE(FoldComplete(dir / "f0"));
  // Wrong shapes are refused before anything is written.
  FoldOutput bad = folds[1];
  bad.likelihoods[0].conservativeResize(3, Eigen::NoChange);
  EXPECT_THROW(WriteFoldOutput(dir / "f1", bad), InputError);
  EXPECT_FALSE(fs::exists(dir / "f1" / kFoldDoneMarker));
}

TEST(GraspReport, NumbersTablesAndFigures) {
  testing::TempDir dir;
  const io::GraspSamples s = testing::SyntheticGrasps({.subjects = 5, .objects = 1, .classes = 5});
  const auto folds = MakeFolds(s);
  GraspReportOptions o;
  o.title = "Test report";
  o.thesis_table = "6.3";
  o.group_kind = "Subject";
  o.config_toml = "split = \"subject\"\n";
  const json r = WriteGraspReport(folds, o, dir.path());

  // Per-fold errors and their mean equal the metric functions applied directly.
  double mean_error = 0;
  for (std::size_t k = 0; k < folds.size(); ++k) {
    const ErrorRates e = ComputeErrors(folds[k].test.label, Argmax(folds[k].likelihoods[2]));
    EXPECT_DOUBLE_EQ(r["folds"][k]["networks"]["combined"]["error"].get<double>(), e.error);
    EXPECT_DOUBLE_EQ(r["folds"][k]["networks"]["combined"]["grasp_error"].get<double>(), e.grasp_error);
    mean_error += e.error / static_cast<double>(folds.size());
  }
  EXPECT_NEAR(r["results"]["combined"]["mean_error"].get<double>(), mean_error, 1e-12);
  EXPECT_NEAR(r["chance_error"].get<double>(), 1 - 1.0 / 6, 1e-12);
  // The better network is better, and the t-test says so.
  EXPECT_LT(r["results"]["combined"]["mean_error"].get<double>(), r["results"]["gaze"]["mean_error"].get<double>());
  ASSERT_EQ(r["ttests"].size(), 1u);
  EXPECT_EQ(r["ttests"][0]["a"], "combined");
  EXPECT_GT(r["ttests"][0]["t"].get<double>(), 0);
  // Thesis comparison: Table 6.3 values and the difference.
  EXPECT_DOUBLE_EQ(r["thesis"]["networks"]["hand"]["mean_error"].get<double>(), 0.168);
  EXPECT_NEAR(r["thesis"]["networks"]["hand"]["ours_minus_thesis_mean_error"].get<double>(),
              r["results"]["hand"]["mean_error"].get<double>() - 0.168, 1e-12);
  EXPECT_TRUE(r["thesis"]["groups_match"].get<bool>());
  // Confusion rows sum to one; the curve lengths follow the options.
  for (const auto& row : r["results"]["hand"]["confusion_normalized"]) {
    double sum = 0;
    for (const auto& x : row) sum += x.get<double>();
    EXPECT_NEAR(sum, 1.0, 1e-9);
  }
  EXPECT_EQ(r["results"]["hand"]["accuracy_normalised_time"]["x"].size(), 50u);
  EXPECT_EQ(r["results"]["hand"]["accuracy_before_touch"]["x"].size(), 16u);  // 0..625 ms at 24 fps

  // Tables in three formats, laid out as Table 6.3 (group rows Error / Grasp Error, Mean last).
  for (const char* stem : {"table-errors", "table-thesis-comparison", "table-touch"})
    for (const char* ext : {".md", ".csv", ".tex"}) EXPECT_TRUE(fs::exists(dir / (std::string(stem) + ext))) << stem << ext;
  const std::string md = testing::ReadText(dir / "table-errors.md");
  EXPECT_NE(md.find("| Subject s1 | Error |"), std::string::npos) << md;
  EXPECT_NE(md.find("| Mean | Error |"), std::string::npos) << md;
  EXPECT_NE(md.find("**"), std::string::npos);  // best per row in bold
  const std::string cmp = testing::ReadText(dir / "table-thesis-comparison.csv");
  EXPECT_NE(cmp.find("0.168"), std::string::npos) << cmp;
  const std::string report = testing::ReadText(dir / "report.md");
  for (const char* part : {"## Error and grasp error", "## Beside the thesis", "## Paired t-test", "## Reading", "confusion-hand.png", "accuracy-before-touch.png"})
    EXPECT_NE(report.find(part), std::string::npos) << part;
  for (const char* f : {"results.json", "config.toml", "provenance.json"}) EXPECT_TRUE(fs::exists(dir / f)) << f;
  EXPECT_EQ(report.find("DEGENERATE"), std::string::npos);

  // Every figure renders: PNG header, the requested size, more than a blank image's bytes; and its SVG.
  ASSERT_GE(r["figures"].size(), 8u);  // 3 confusion + 3 area + 2 accuracy
  for (const auto& f : r["figures"]) {
    const fs::path png = dir / (f.get<std::string>() + ".png");
    const report::PngInfo info = report::ReadPngInfo(png);
    EXPECT_TRUE(info.valid) << png;
    EXPECT_GE(info.width, 600) << png;
    EXPECT_GE(info.height, 500) << png;
    EXPECT_GT(fs::file_size(png), 8000u) << png;
    EXPECT_GT(fs::file_size(dir / (f.get<std::string>() + ".svg")), 2000u) << png;
  }
}

TEST(GraspReport, ANetworkAnsweringOneClassIsFlaggedDegenerate) {
  testing::TempDir dir;
  const io::GraspSamples s = testing::SyntheticGrasps({.subjects = 3, .objects = 1, .classes = 3});
  auto folds = MakeFolds(s);
  for (auto& f : folds) {
    f.likelihoods[1].setConstant(0.1f);
    f.likelihoods[1].col(0).setConstant(0.8f);  // gaze: idle on every frame
  }
  GraspReportOptions o;
  o.group_kind = "Subject";
  o.figures = false;
  WriteGraspReport(folds, o, dir.path());
  const std::string report = testing::ReadText(dir / "report.md");
  EXPECT_NE(report.find("DEGENERATE: Gaze NN answers idle on every test frame"), std::string::npos) << report;
  EXPECT_EQ(report.find("DEGENERATE: Hand"), std::string::npos) << report;
  EXPECT_EQ(report.find("DEGENERATE: Combined"), std::string::npos) << report;
}

TEST(GraspReport, MismatchedFoldsAreRefused) {
  const io::GraspSamples s = testing::SyntheticGrasps({.subjects = 2, .objects = 1});
  auto folds = MakeFolds(s);
  folds[1].networks = {"hand", "gaze", "other"};
  EXPECT_THROW(GraspResults(folds, {}), InputError);
  EXPECT_THROW(GraspResults({}, {}), UsageError);
  auto fine = MakeFolds(s);
  GraspReportOptions o;
  o.thesis_table = "9.9";
  EXPECT_THROW(GraspResults(fine, o), ConfigError);
}

}  // namespace HANDPOSE_TEST_FILE_ID
}  // namespace
}  // namespace handpose::eval
