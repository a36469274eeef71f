// After construction, streaming estimation (kept labels and relabel events, through the C
// ABI too) allocates nothing: this binary replaces global operator new with a counting one.
#include <atomic>
#include <cstdlib>
#include <new>
#include <random>

#include <gtest/gtest.h>

#include "testing/counting_allocator.hpp"

#include "handpose/runtime/streaming_predictor.hpp"
#include "handpose_runtime.h"
#include "synthetic_grasp_model.hpp"
#include "synthetic_model.hpp"

namespace handpose::runtime {
namespace {
namespace HANDPOSE_TEST_FILE_ID {

TEST(NoAllocation, CountingAllocatorSeesAllocations) {
  const long before = ::handpose::testing::AllocationCount();
  // Through a volatile pointer: the compiler may not elide a new whose result escapes.
  std::vector<int>* volatile v = new std::vector<int>(100);
  delete v;
  EXPECT_GE(::handpose::testing::AllocationCount() - before, 2);  // the check itself can fail
}

TEST(NoAllocation, StreamingFramesAllocateNothing) {
  const auto bytes = Serialize(test::MakeModel(7, 500, 2).ToFile());
  hp_model* model = nullptr;
  ASSERT_EQ(hp_model_load_memory(bytes.data(), bytes.size(), &model), HP_OK) << hp_last_error();
  hp_estimator* est = nullptr;
  ASSERT_EQ(hp_estimator_create(model, &est), HP_OK);
  auto cxx_model = std::make_shared<const EstimationModel>(test::MakeModel(8, 500, 3));
  StreamingEstimator cxx(cxx_model);
  std::mt19937_64 rng(1);
  std::uniform_real_distribution<double> pos(1.0, 6.0);
  std::vector<hp_contact> frames(5 * 400);
  for (auto& c : frames) c = {0, pos(rng), pos(rng)};
  double pose[10];
  hp_frame_info info;
  int relabels = 0;
  const long before = ::handpose::testing::AllocationCount();
  for (int i = 0; i < 400; ++i) {
    const int k = 1 + (i / 7) % 5;
    hp_contact* f = &frames[static_cast<std::size_t>(5 * i)];
    for (int c = 0; c < k; ++c) f[c].id = (i / 21) * 10 + c;  // new ids every 21 frames
    ASSERT_EQ(hp_estimator_update(est, f, k, pose, 10, &info), HP_OK);
    relabels += info.relabelled;
    ASSERT_EQ(cxx.Update(reinterpret_cast<const Contact*>(f), k, pose), Status::kOk);
  }
  // Errors and empty frames too (messages go to fixed buffers).
  hp_contact bad[2] = {{1, 0.0, 0.0}, {1, 1.0, 1.0}};
  EXPECT_EQ(hp_estimator_update(est, bad, 2, pose, 10, &info), HP_ERR_INPUT);
  EXPECT_EQ(hp_estimator_update(est, bad, 0, pose, 10, &info), HP_NO_CONTACTS);
  const long allocations = ::handpose::testing::AllocationCount() - before;
  EXPECT_EQ(allocations, 0);
  EXPECT_GT(relabels, 20);  // relabel events were part of the window
  hp_estimator_free(est);
  hp_model_free(model);
}

TEST(NoAllocation, StreamingPredictionAllocatesNothing) {
  // 2 LSTM layers (the deeper-layer path), gaze validity, templates; both modes, C ABI too.
  const auto data = test::MakeGraspModel(3, 3, 16, 2, 9, true, true);
  const auto bytes = Serialize(data.ToFile());
  hp_model* model = nullptr;
  ASSERT_EQ(hp_model_load_memory(bytes.data(), bytes.size(), &model), HP_OK) << hp_last_error();
  hp_predictor* windowed = nullptr;
  hp_predictor* streaming = nullptr;
  ASSERT_EQ(hp_predictor_create(model, HP_PREDICT_WINDOWED, &windowed), HP_OK);
  ASSERT_EQ(hp_predictor_create(model, HP_PREDICT_STREAMING, &streaming), HP_OK);
  StreamingPredictor cxx(std::make_shared<const GraspModel>(data), PredictionMode::kWindowed);
  const auto samples = test::RandomSamples(data, 100, 2);
  float like[3];
  double pose[3];
  const float bad[3] = {0.0f, 0.0f, 0.5f};
  const long before = ::handpose::testing::AllocationCount();
  for (std::size_t i = 0; i < samples.size(); ++i) {
    if (i == 50) {
      ASSERT_EQ(hp_predictor_reset(windowed), HP_OK);
      cxx.Reset();
    }
    ASSERT_EQ(hp_predictor_update(windowed, samples[i].data(), 3, like, 3), HP_OK);
    ASSERT_EQ(hp_predictor_update(streaming, samples[i].data(), 3, like, 3), HP_OK);
    ASSERT_EQ(hp_predictor_grasp_pose(windowed, pose, 3), HP_OK);
    ASSERT_EQ(cxx.Update(samples[i].data(), 3, like), Status::kOk);
  }
  EXPECT_EQ(hp_predictor_update(streaming, bad, 3, like, 3), HP_ERR_INPUT);
  EXPECT_EQ(::handpose::testing::AllocationCount() - before, 0);
  hp_predictor_free(windowed);
  hp_predictor_free(streaming);
  hp_model_free(model);
}

}  // namespace HANDPOSE_TEST_FILE_ID
}  // namespace
}  // namespace handpose::runtime
