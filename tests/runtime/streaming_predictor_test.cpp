// Streaming grasp prediction against a double-precision reference written from the formulas
// (synthetic_grasp_model.hpp): windowed = LSTM over the last L samples, streaming = over the
// whole trial; Reset, invalid gaze frames, bad input, template blending (brute force), the
// file round trip, the C ABI and a fuzzed loader. Tolerance 1e-5 on likelihoods (float32
// runtime vs float64 reference; the observed error is printed).
#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "handpose/runtime/streaming_predictor.hpp"
#include "handpose_runtime.h"
#include "synthetic_grasp_model.hpp"
#include "synthetic_model.hpp"

namespace handpose::runtime {
namespace {
namespace HANDPOSE_TEST_FILE_ID {

constexpr double kTol = 1e-5;

std::vector<std::vector<float>> Slice(const std::vector<std::vector<float>>& s, int begin, int end) {
  return {s.begin() + begin, s.begin() + end};
}

double CheckAgainstReference(const GraspModelData& data, PredictionMode mode, int frames) {
  auto model = std::make_shared<const GraspModel>(data);
  StreamingPredictor p(model, mode);
  const auto samples = test::RandomSamples(data, frames, 11);
  std::vector<float> like(static_cast<std::size_t>(data.num_classes()));
  double worst = 0;
  for (int t = 0; t < frames; ++t) {
    EXPECT_EQ(p.Update(samples[std::size_t(t)].data(), data.num_channels(), like.data()), Status::kOk) << p.last_error();
    const int begin = mode == PredictionMode::kWindowed ? std::max(0, t - data.sequence_length + 1) : 0;
    const auto ref = test::ReferenceLikelihoods(data, Slice(samples, begin, t + 1));
    double sum = 0;
    for (int c = 0; c < data.num_classes(); ++c) {
      EXPECT_NEAR(like[std::size_t(c)], ref[std::size_t(c)], kTol) << "frame " << t << " class " << c;
      worst = std::max(worst, std::abs(like[std::size_t(c)] - ref[std::size_t(c)]));
      sum += like[std::size_t(c)];
    }
    EXPECT_NEAR(sum, 1.0, 1e-6);
  }
  return worst;
}

TEST(StreamingPredictor, WindowedMatchesReference) {
  const double gaze = CheckAgainstReference(test::MakeGraspModel(1), PredictionMode::kWindowed, 40);
  const double vr = CheckAgainstReference(test::MakeGraspModel(2, 27, 16, 2, 7, false), PredictionMode::kWindowed, 40);
  std::cout << "max |runtime - reference|: gaze " << gaze << ", 2-layer VR " << vr << "\n";
}

TEST(StreamingPredictor, StreamingMatchesReferenceOverTheWholeTrial) {
  const double gaze = CheckAgainstReference(test::MakeGraspModel(3), PredictionMode::kStreaming, 40);
  const double vr = CheckAgainstReference(test::MakeGraspModel(4, 27, 16, 2, 7, false), PredictionMode::kStreaming, 40);
  std::cout << "max |runtime - reference|: gaze " << gaze << ", 2-layer VR " << vr << "\n";
}

TEST(StreamingPredictor, ModesAgreeUntilTheWindowIsFullAndResetStartsATrial) {
  const auto data = test::MakeGraspModel(5, 3, 8, 1, 6);
  auto model = std::make_shared<const GraspModel>(data);
  StreamingPredictor w(model, PredictionMode::kWindowed), s(model, PredictionMode::kStreaming);
  const auto samples = test::RandomSamples(data, 20, 3);
  float lw[3], ls[3];
  double after_window = 0;
  for (int t = 0; t < 20; ++t) {
    if (t == 10) {  // a new trial
      w.Reset();
      s.Reset();
    }
    ASSERT_EQ(w.Update(samples[std::size_t(t)].data(), 3, lw), Status::kOk);
    ASSERT_EQ(s.Update(samples[std::size_t(t)].data(), 3, ls), Status::kOk);
    const int in_trial = t < 10 ? t : t - 10;
    for (int c = 0; c < 3; ++c) {
      if (in_trial < 6) EXPECT_NEAR(lw[c], ls[c], 1e-6) << t;
      else after_window = std::max(after_window, double(std::abs(lw[c] - ls[c])));
    }
    if (t >= 10) {
      const auto ref = test::ReferenceLikelihoods(data, Slice(samples, 10, t + 1));
      for (int c = 0; c < 3; ++c) EXPECT_NEAR(ls[c], ref[std::size_t(c)], kTol);
    }
  }
  EXPECT_GT(after_window, 1e-4);  // past L frames the streaming state remembers more
}

TEST(StreamingPredictor, BadInputIsAnErrorAndLeavesTheStateAlone) {
  const auto data = test::MakeGraspModel(6);
  auto model = std::make_shared<const GraspModel>(data);
  StreamingPredictor a(model, PredictionMode::kStreaming), b(model, PredictionMode::kStreaming);
  const auto samples = test::RandomSamples(data, 8, 4);
  float la[3], lb[3];
  const float nan_valid[3] = {std::nanf(""), 1.0f, 1.0f};
  const float half_valid[3] = {1.0f, 1.0f, 0.5f};
  for (int t = 0; t < 8; ++t) {
    ASSERT_EQ(a.Update(samples[std::size_t(t)].data(), 3, la), Status::kOk);
    if (t == 3) {
      EXPECT_EQ(a.Update(nan_valid, 3, la), Status::kInput);
      EXPECT_NE(std::string(a.last_error()).find("ch0"), std::string::npos) << a.last_error();
      EXPECT_EQ(a.Update(half_valid, 3, la), Status::kInput);
      EXPECT_NE(std::string(a.last_error()).find("0 or 1"), std::string::npos) << a.last_error();
      EXPECT_EQ(a.Update(half_valid, 2, la), Status::kInput);
      EXPECT_NE(std::string(a.last_error()).find("expects 3"), std::string::npos) << a.last_error();
    }
    ASSERT_EQ(b.Update(samples[std::size_t(t)].data(), 3, lb), Status::kOk);
    for (int c = 0; c < 3; ++c) EXPECT_EQ(la[c], lb[c]);
  }
  const float invalid_nan[3] = {std::nanf(""), std::nanf(""), 0.0f};  // no gaze: values ignored
  EXPECT_EQ(a.Update(invalid_nan, 3, la), Status::kOk);
  EXPECT_TRUE(std::isfinite(la[0]));
}

TEST(StreamingPredictor, GraspPoseBlendsTemplatesByLikelihood) {
  const auto data = test::MakeGraspModel(7, 3, 8, 1, 5, true, true);
  auto model = std::make_shared<const GraspModel>(data);
  StreamingPredictor p(model, PredictionMode::kWindowed);
  double pose[3];
  EXPECT_EQ(p.GraspPose(pose), Status::kInvalidArgument);  // nothing fed yet
  const auto samples = test::RandomSamples(data, 12, 5);
  for (const auto& s : samples) {
    ASSERT_EQ(p.Update(s.data(), 3, nullptr), Status::kOk);
    ASSERT_EQ(p.GraspPose(pose), Status::kOk);
    const auto& l = p.likelihoods();
    for (int d = 1; d < 3; ++d)
      EXPECT_NEAR(pose[d], l[0] * data.templates(d, 0) + l[1] * data.templates(d, 1) + l[2] * data.templates(d, 2), 1e-12);
    // The wrapping DOF: the angle minimising sum_c p_c (1 - cos(a - t_c)), by brute force.
    double best = 0, best_cost = 1e9;
    for (int k = 0; k < 200000; ++k) {
      const double a = -M_PI + 2 * M_PI * k / 200000.0;
      double cost = 0;
      for (int c = 0; c < 3; ++c) cost += l[c] * (1 - std::cos(a - data.templates(0, c)));
      if (cost < best_cost) best_cost = cost, best = a;
    }
    EXPECT_NEAR(std::remainder(pose[0] - best, 2 * M_PI), 0.0, 1e-4);
  }
}

TEST(StreamingPredictor, FileRoundTripIsExact) {
  const auto data = test::MakeGraspModel(8, 27, 16, 2, 7, false, false);
  const auto bytes = Serialize(data.ToFile());
  auto loaded = GraspModel::FromBytes(bytes.data(), bytes.size(), "m.hprt");
  auto direct = std::make_shared<const GraspModel>(data);
  EXPECT_EQ(loaded->data().channel_names, data.channel_names);
  EXPECT_EQ(loaded->data().sequence_length, 7);
  StreamingPredictor a(loaded, PredictionMode::kWindowed), b(direct, PredictionMode::kWindowed);
  float la[3], lb[3];
  for (const auto& s : test::RandomSamples(data, 10, 6)) {
    ASSERT_EQ(a.Update(s.data(), 27, la), Status::kOk);
    ASSERT_EQ(b.Update(s.data(), 27, lb), Status::kOk);
    for (int c = 0; c < 3; ++c) EXPECT_EQ(la[c], lb[c]);
  }
  // A wrongly shaped layer is named.
  auto bad = data.ToFile();
  bad.Put("lstm/1/w_ih", std::vector<float>(64 * 15, 0.0f), {64, 15});
  try {
    GraspModelData::FromFile(bad);
    ADD_FAILURE() << "mis-shaped layer accepted";
  } catch (const RuntimeError& e) {
    EXPECT_EQ(e.status(), Status::kFormat);
    EXPECT_NE(std::string(e.what()).find("lstm/1/w_ih"), std::string::npos) << e.what();
  }
}

TEST(StreamingPredictor, CApi) {
  const auto data = test::MakeGraspModel(9, 3, 8, 1, 5, true, true);
  const auto bytes = Serialize(data.ToFile());
  hp_model* model = nullptr;
  ASSERT_EQ(hp_model_load_memory(bytes.data(), bytes.size(), &model), HP_OK) << hp_last_error();
  EXPECT_EQ(hp_model_kind(model), HP_KIND_GRASP_PREDICTION);
  EXPECT_EQ(hp_model_num_classes(model), 3);
  EXPECT_STREQ(hp_model_class_name(model, 1), "power");
  EXPECT_EQ(hp_model_class_name(model, 3), nullptr);
  EXPECT_EQ(hp_model_num_channels(model), 3);
  EXPECT_STREQ(hp_model_channel_name(model, 2), "ch2");
  EXPECT_EQ(hp_model_sequence_length(model), 5);
  EXPECT_EQ(hp_model_num_dofs(model), 3);
  EXPECT_STREQ(hp_model_dof_name(model, 0), "root_rz");
  hp_estimator* est = nullptr;
  EXPECT_EQ(hp_estimator_create(model, &est), HP_ERR_KIND);
  hp_predictor* pred = nullptr;
  EXPECT_EQ(hp_predictor_create(model, 7, &pred), HP_ERR_ARGUMENT);
  ASSERT_EQ(hp_predictor_create(model, HP_PREDICT_WINDOWED, &pred), HP_OK);
  hp_model_free(model);  // the predictor keeps it alive
  double pose[3];
  EXPECT_EQ(hp_predictor_grasp_pose(pred, pose, 3), HP_ERR_ARGUMENT);
  StreamingPredictor cxx(std::make_shared<const GraspModel>(data), PredictionMode::kWindowed);
  float like[3], cxx_like[3];
  for (const auto& s : test::RandomSamples(data, 9, 7)) {
    ASSERT_EQ(hp_predictor_update(pred, s.data(), 3, like, 3), HP_OK) << hp_last_error();
    ASSERT_EQ(cxx.Update(s.data(), 3, cxx_like), Status::kOk);
    for (int c = 0; c < 3; ++c) EXPECT_EQ(like[c], cxx_like[c]);
  }
  EXPECT_EQ(hp_predictor_grasp_pose(pred, pose, 3), HP_OK);
  EXPECT_EQ(hp_predictor_update(pred, data.mean.data(), 3, like, 2), HP_ERR_ARGUMENT);
  const float bad[3] = {1, 2, 3};
  EXPECT_EQ(hp_predictor_update(pred, bad, 3, like, 3), HP_ERR_INPUT);
  EXPECT_NE(std::string(hp_last_error()).find("0 or 1"), std::string::npos);
  EXPECT_EQ(hp_predictor_reset(pred), HP_OK);
  EXPECT_EQ(hp_predictor_grasp_pose(pred, pose, 3), HP_ERR_ARGUMENT);
  hp_predictor_free(pred);

  const auto est_bytes = Serialize(test::MakeModel(1, 30).ToFile());
  ASSERT_EQ(hp_model_load_memory(est_bytes.data(), est_bytes.size(), &model), HP_OK);
  EXPECT_EQ(hp_predictor_create(model, HP_PREDICT_STREAMING, &pred), HP_ERR_KIND);
  EXPECT_EQ(hp_model_num_classes(model), -1);
  hp_model_free(model);
}

TEST(StreamingPredictor, FuzzedFilesNeverCrash) {
  const auto valid = Serialize(test::MakeGraspModel(10, 3, 4, 2, 3, true, true).ToFile());
  std::mt19937_64 rng(99);
  int accepted = 0, rejected = 0;
  for (int trial = 0; trial < 2000; ++trial) {
    auto b = valid;
    for (int e = 0, edits = 1 + int(rng() % 3); e < edits && !b.empty(); ++e) {
      const std::size_t at = rng() % b.size();
      switch (rng() % 3) {
        case 0: b[at] ^= static_cast<unsigned char>(1u << (rng() % 8)); break;
        case 1: b[at] = static_cast<unsigned char>(rng()); break;
        case 2: b.resize(at); break;
      }
    }
    if (trial % 2 == 0 && b.size() >= kHeaderBytes) {  // repair the checksum: reach the schema checks
      std::uint32_t crc = Crc32(b.data(), kHeaderBytes - 4);
      crc = Crc32(b.data() + kHeaderBytes, b.size() - kHeaderBytes, crc);
      for (int i = 0; i < 4; ++i) b[kHeaderBytes - 4 + i] = static_cast<unsigned char>(crc >> (8 * i));
    }
    hp_model* model = nullptr;
    const hp_status s = hp_model_load_memory(b.data(), b.size(), &model);
    if (s != HP_OK) {
      EXPECT_LT(s, 0);
      EXPECT_GT(std::string(hp_last_error()).size(), 10u);
      ++rejected;
      continue;
    }
    ++accepted;
    if (hp_model_kind(model) == HP_KIND_GRASP_PREDICTION) {
      hp_predictor* p = nullptr;
      ASSERT_EQ(hp_predictor_create(model, HP_PREDICT_WINDOWED, &p), HP_OK);
      std::vector<float> sample(static_cast<std::size_t>(hp_model_num_channels(model)), 0.0f);
      std::vector<float> like(static_cast<std::size_t>(hp_model_num_classes(model)));
      const hp_status u = hp_predictor_update(p, sample.data(), int(sample.size()), like.data(), int(like.size()));
      EXPECT_TRUE(u == HP_OK || u == HP_ERR_INPUT) << hp_last_error();
      hp_predictor_free(p);
    }
    hp_model_free(model);
  }
  std::cout << accepted << " mutated files accepted (e.g. changed weights), " << rejected << " rejected\n";
  EXPECT_GT(rejected, 1000);
}

}  // namespace HANDPOSE_TEST_FILE_ID
}  // namespace
}  // namespace handpose::runtime
