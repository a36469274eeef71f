// EvaluateMethods' choice of test frames: a finger combination that training shows only in
// passing (below min_combination_share of its contact frames) is left out like an absent
// one, counted per combination; per-frame masks match the evaluated frames.
#include <cmath>

#include <gtest/gtest.h>

#include "handpose/core/error.hpp"
#include "handpose/estimation/evaluation.hpp"
#include "synthetic_session.hpp"
#include "testing/testing.hpp"

namespace handpose::estimation {
namespace {
namespace HANDPOSE_TEST_FILE_ID {

TEST(Evaluation, CombinationsSeenOnlyInPassingAreLeftOut) {
  const kinematics::HandModel model = test::LoadHand(testing::SourceDir());
  test::SyntheticOptions o;
  o.masks = {0b00111, 0b00011};  // T+I+M and T+I, 5 trials each
  o.trials = 10;
  o.frames_per_trial = 30;
  TrainingSet train = test::MakeSyntheticSession(model, o);
  // Two frames of a T+I+M trial show I+M only, like a staggered landing: 2 of the 300
  // contact frames (0.67 %, below the default 1 %).
  for (int row : {3, 4}) train.touches[static_cast<std::size_t>(row)].down_mask = 0b00110;
  o.masks = {0b00111, 0b00110, 0b00011, 0b00001};  // test: recorded, transient, recorded, one finger
  o.trials = 4;
  o.frames_per_trial = 20;
  o.seed = 7;
  const TrainingSet test_set = test::MakeSyntheticSession(model, o);

  EvaluationOptions options;
  options.methods = {"nn"};
  options.timing_repeats = 0;
  options.trace_iterations = 0;
  options.holdout_fraction = 0;
  const EvaluationResult r = EvaluateMethods(model, train, test_set, options);
  EXPECT_EQ(r.frames.size(), 40u);  // T+I+M and T+I
  EXPECT_EQ(r.skipped_too_few_contacts, 20);
  EXPECT_EQ(r.skipped_unseen_combination, 20);
  ASSERT_EQ(r.skipped_combination_frames.size(), 1u);
  EXPECT_EQ(r.skipped_combination_frames.at(0b00110), 20);
  EXPECT_EQ(r.train_combination_frames.at(0b00110), 2);
  EXPECT_EQ(r.train_combination_frames.at(0b00111), 148);
  ASSERT_EQ(r.down_mask.size(), r.frames.size());
  for (std::size_t i = 0; i < r.frames.size(); ++i)
    EXPECT_EQ(r.down_mask[i], test_set.touches[static_cast<std::size_t>(r.frames[i])].down_mask);

  options.min_combination_share = 0;  // every combination seen at all counts
  const EvaluationResult all = EvaluateMethods(model, train, test_set, options);
  EXPECT_EQ(all.frames.size(), 60u);
  EXPECT_EQ(all.skipped_unseen_combination, 0);

  options.min_combination_share = 1.5;
  EXPECT_THROW(EvaluateMethods(model, train, test_set, options), ConfigError);
}

TEST(Evaluation, HoldoutScoresEncodingsOnUnseenTrainingFrames) {
  const kinematics::HandModel model = test::LoadHand(testing::SourceDir());
  test::SyntheticOptions o;
  o.trials = 10;
  o.frames_per_trial = 40;
  const TrainingSet train = test::MakeSyntheticSession(model, o);
  o.seed = 3;
  o.trials = 2;
  const TrainingSet test_set = test::MakeSyntheticSession(model, o);
  EvaluationOptions options;
  options.methods = {"linear", "nn"};
  options.timing_repeats = 0;
  options.trace_iterations = 0;
  const EvaluationResult r = EvaluateMethods(model, train, test_set, options);
  ASSERT_TRUE(r.holdout.contains("linear"));
  EXPECT_FALSE(r.holdout.contains("nn"));  // only encodings are refitted
  const HoldoutResult& h = r.holdout.at("linear");
  EXPECT_EQ(h.train_frames + h.holdout_frames, 400);  // every training frame has >= 2 contacts
  EXPECT_GT(h.holdout_frames, 40);
  EXPECT_LT(h.holdout_frames, 120);
  EXPECT_GT(h.joint_angle_deg, 0.0);
  EXPECT_TRUE(std::isfinite(h.wrist_cm));
}

}  // namespace HANDPOSE_TEST_FILE_ID
}  // namespace
}  // namespace handpose::estimation
