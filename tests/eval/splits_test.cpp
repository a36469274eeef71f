// Split hygiene: every fold's test and training frames come from disjoint groups (checked by
// the group ids of the frames themselves), windows of test frames stay inside test trials,
// normalisation statistics do not see the test fold, and fold files round-trip.
#include <set>

#include <gtest/gtest.h>

#include "handpose/core/error.hpp"
#include "handpose/eval/centroid_baseline.hpp"
#include "handpose/eval/splits.hpp"
#include "synthetic_grasps.hpp"
#include "testing/testing.hpp"

namespace handpose::eval {
namespace {
namespace HANDPOSE_TEST_FILE_ID {

using testing::SyntheticGrasps;

std::set<int> Ids(const io::GraspSamples& s, const std::vector<std::int32_t>& column) {
  (void)s;
  return std::set<int>(column.begin(), column.end());
}

void ExpectHygiene(const io::GraspSamples& s, const FoldPlan& plan, SplitKind kind) {
  std::multiset<std::string> tested;
  for (const Fold& fold : plan.folds) {
    const io::GraspSamples test = io::SelectTrials(s, TrialMask(s, fold.test_trials));
    const io::GraspSamples train = io::SelectTrials(s, TrialMask(s, fold.train_trials));
    EXPECT_EQ(test.size() + train.size(), s.size()) << fold.name;
    // Disjoint by the frames' own group ids.
    const auto& test_group = kind == SplitKind::kSubject ? test.subject : kind == SplitKind::kObject ? test.object : test.trial;
    const auto& train_group = kind == SplitKind::kSubject ? train.subject : kind == SplitKind::kObject ? train.object : train.trial;
    const std::set<int> a = Ids(test, test_group), b = Ids(train, train_group);
    for (int g : a) {
      EXPECT_EQ(b.count(g), 0u) << fold.name << ": group " << g << " in test and train";
    }
    if (kind != SplitKind::kKFold && kind != SplitKind::kTrial) {
      EXPECT_EQ(a.size(), 1u) << fold.name;
    }
    // Trials are disjoint in every split, and every window of a test frame holds test frames only.
    for (int t : Ids(test, test.trial)) {
      EXPECT_EQ(Ids(train, train.trial).count(t), 0u);
    }
    for (const int length : {1, 5, 50}) {
      const auto windows = io::Windows(test, length);
      for (std::int64_t r = 0; r < test.size(); ++r) {
        const auto w = windows[static_cast<std::size_t>(r)];
        ASSERT_LE(w.begin, r);
        ASSERT_EQ(w.end, r + 1);
        for (std::int64_t k = w.begin; k < w.end; ++k) ASSERT_EQ(test.trial[static_cast<std::size_t>(k)], test.trial[static_cast<std::size_t>(r)]);
      }
    }
    for (const auto& t : fold.test_trials) tested.insert(t);
  }
  EXPECT_EQ(tested.size(), s.trial_names.size());
  EXPECT_EQ(std::set<std::string>(tested.begin(), tested.end()).size(), s.trial_names.size()) << "a trial tested twice";
  EXPECT_NO_THROW(CheckFoldPlan(plan, s, "plan"));
}

TEST(Splits, LeaveOneSubjectOut) {
  const io::GraspSamples s = SyntheticGrasps({.subjects = 4, .objects = 2});
  const FoldPlan plan = MakeFolds(s, {.kind = SplitKind::kSubject});
  ASSERT_EQ(plan.folds.size(), 4u);
  EXPECT_EQ(plan.folds[2].name, "s3");
  EXPECT_EQ(plan.folds[2].test_trials, (std::vector<std::string>{"s3-o1", "s3-o2"}));
  ExpectHygiene(s, plan, SplitKind::kSubject);
}

TEST(Splits, LeaveOneObjectOut) {
  const io::GraspSamples s = SyntheticGrasps({.subjects = 2, .objects = 3});
  const FoldPlan plan = MakeFolds(s, {.kind = SplitKind::kObject});
  ASSERT_EQ(plan.folds.size(), 3u);
  EXPECT_EQ(plan.folds[0].test_trials, (std::vector<std::string>{"s1-o1", "s2-o1"}));
  ExpectHygiene(s, plan, SplitKind::kObject);
}

TEST(Splits, LeaveOneTrialOutAndKFold) {
  const io::GraspSamples s = SyntheticGrasps({.subjects = 3, .objects = 3});
  const FoldPlan trial = MakeFolds(s, {.kind = SplitKind::kTrial});
  EXPECT_EQ(trial.folds.size(), 9u);
  ExpectHygiene(s, trial, SplitKind::kTrial);
  const FoldPlan k4 = MakeFolds(s, {.kind = SplitKind::kKFold, .k = 4, .seed = 11});
  ASSERT_EQ(k4.folds.size(), 4u);
  ExpectHygiene(s, k4, SplitKind::kKFold);
  for (const auto& f : k4.folds) EXPECT_GE(f.test_trials.size(), 2u);  // 9 trials dealt to 4 folds
  // Deterministic in the seed, and another seed deals differently.
  const FoldPlan again = MakeFolds(s, {.kind = SplitKind::kKFold, .k = 4, .seed = 11});
  const FoldPlan other = MakeFolds(s, {.kind = SplitKind::kKFold, .k = 4, .seed = 12});
  bool same = true, differs = false;
  for (std::size_t f = 0; f < 4; ++f) {
    same = same && again.folds[f].test_trials == k4.folds[f].test_trials;
    differs = differs || other.folds[f].test_trials != k4.folds[f].test_trials;
  }
  EXPECT_TRUE(same);
  EXPECT_TRUE(differs);
  EXPECT_THROW(MakeFolds(s, {.kind = SplitKind::kKFold, .k = 10}), UsageError);
}

TEST(Splits, ObjectSplitNeedsOneObjectPerTrial) {
  io::GraspSamples s = SyntheticGrasps({.subjects = 2, .objects = 2});
  s.object[5] = 1 - s.object[5];
  try {
    MakeFolds(s, {.kind = SplitKind::kObject});
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("one object per trial"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("s1-o1"), std::string::npos) << e.what();
  }
  EXPECT_THROW(ParseSplitKind("objects"), UsageError);
}

TEST(Splits, NormalisationStatisticsIgnoreTheTestFold) {
  // Moving every test frame's gaze far away must not change the model fitted on the training
  // folds (its standardisation and centroids), while it does change a fit on all frames.
  const io::GraspSamples s = SyntheticGrasps({.subjects = 3, .objects = 1});
  const FoldPlan plan = MakeFolds(s, {.kind = SplitKind::kSubject});
  const Fold& fold = plan.folds[1];
  io::GraspSamples moved = s;
  const std::vector<bool> test_mask = TrialMask(s, fold.test_trials);
  for (std::int64_t r = 0; r < s.size(); ++r)
    if (test_mask[static_cast<std::size_t>(s.trial[static_cast<std::size_t>(r)])]) moved.gaze_rel.row(r).array() += 500.0f;
  const CentroidModel a = FitCentroid(io::SelectTrials(s, TrialMask(s, fold.train_trials)));
  const CentroidModel b = FitCentroid(io::SelectTrials(moved, TrialMask(moved, fold.train_trials)));
  EXPECT_TRUE(a.mean.isApprox(b.mean));
  EXPECT_TRUE(a.scale.isApprox(b.scale));
  EXPECT_TRUE(a.centroids.isApprox(b.centroids));
  EXPECT_FALSE(FitCentroid(s).mean.isApprox(FitCentroid(moved).mean));
}

TEST(Splits, CentroidWindowFeaturesStayInTheTrial) {
  // The window mean of a trial's first frame is that frame's gaze, whatever precedes it in the file.
  const io::GraspSamples s = SyntheticGrasps({.subjects = 2, .objects = 1});
  const Eigen::MatrixXd f = CentroidFeatures(s, 10);
  const auto spans = io::TrialSpans(s);
  ASSERT_EQ(spans.size(), 2u);
  const std::int64_t first = spans[1].begin;
  EXPECT_NEAR(f(first, 3), s.gaze_rel(first, 0), 1e-4);
  EXPECT_NEAR(f(first, 4), s.gaze_rel(first, 1), 1e-4);
  EXPECT_NEAR(f(first + 1, 3), 0.5 * (s.gaze_rel(first, 0) + s.gaze_rel(first + 1, 0)), 1e-4);
}

TEST(Splits, FoldFileRoundTripAndChecks) {
  testing::TempDir dir;
  const io::GraspSamples s = SyntheticGrasps({.subjects = 3, .objects = 2});
  const FoldPlan plan = MakeFolds(s, {.kind = SplitKind::kKFold, .k = 3, .seed = 5});
  WriteFoldPlan(dir / "folds.json", plan);
  const FoldPlan back = ReadFoldPlan(dir / "folds.json");
  EXPECT_EQ(back.kind, SplitKind::kKFold);
  EXPECT_EQ(back.k, 3);
  EXPECT_EQ(back.seed, 5u);
  ASSERT_EQ(back.folds.size(), plan.folds.size());
  for (std::size_t f = 0; f < plan.folds.size(); ++f) {
    EXPECT_EQ(back.folds[f].name, plan.folds[f].name);
    EXPECT_EQ(back.folds[f].test_trials, plan.folds[f].test_trials);
    EXPECT_EQ(back.folds[f].train_trials, plan.folds[f].train_trials);
  }
  // A leaking plan (a test trial also in training) and an unknown trial are refused.
  FoldPlan leak = plan;
  leak.folds[0].train_trials.push_back(leak.folds[0].test_trials.front());
  EXPECT_THROW(CheckFoldPlan(leak, s, "leak.json"), InputError);
  FoldPlan unknown = plan;
  unknown.folds[0].test_trials.push_back("nope");
  EXPECT_THROW(CheckFoldPlan(unknown, s, "unknown.json"), InputError);
  EXPECT_THROW(TrialMask(s, {"nope"}), InputError);
  testing::WriteText(dir / "bad.json", "{\"format\": \"other\"}");
  EXPECT_THROW(ReadFoldPlan(dir / "bad.json"), InputError);
  testing::WriteText(dir / "broken.json", "{\"format\": ");
  EXPECT_THROW(ReadFoldPlan(dir / "broken.json"), InputError);
}

}  // namespace HANDPOSE_TEST_FILE_ID
}  // namespace
}  // namespace handpose::eval
