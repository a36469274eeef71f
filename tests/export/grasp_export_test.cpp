// Gaze and VR networks trained by lib/prediction, exported to the runtime format and run
// through the C ABI frame by frame, reproduce libtorch's likelihoods (Predict) on the same
// samples: windowed against the trained model, streaming against Predict's streaming mode.
// Tolerance 1e-5 absolute per likelihood (float32 on both sides; the error is printed).
#include <gtest/gtest.h>

#include "handpose/core/error.hpp"
#include "handpose/export/grasp_export.hpp"
#include "handpose_runtime.h"
#include "trained_grasp_model.hpp"

namespace handpose::exporter {
namespace {
namespace HANDPOSE_TEST_FILE_ID {

using prediction::NetworkKind;

constexpr double kTol = 1e-5;

double StreamThroughCApi(const test::TrainedGrasp& t, hp_prediction_mode mode, const Eigen::MatrixXf& reference) {
  const auto bytes = runtime::Serialize(ToRuntimeGrasp(t.weights, Provenance{}).ToFile());
  hp_model* model = nullptr;
  EXPECT_EQ(hp_model_load_memory(bytes.data(), bytes.size(), &model), HP_OK) << hp_last_error();
  const int C = hp_model_num_classes(model), D = hp_model_num_channels(model);
  EXPECT_EQ(C, static_cast<int>(t.data.class_names.size()));
  EXPECT_EQ(hp_model_sequence_length(model), 6);
  hp_predictor* p = nullptr;
  EXPECT_EQ(hp_predictor_create(model, mode, &p), HP_OK);
  hp_model_free(model);
  const Eigen::MatrixXf x = test::RawChannels(t, std::nanf(""));
  EXPECT_EQ(x.cols(), D);
  const auto starts = test::TrialStarts(t.data);
  std::vector<float> like(static_cast<std::size_t>(C));
  double worst = 0;
  for (std::size_t k = 0; k + 1 < starts.size(); ++k) {
    EXPECT_EQ(hp_predictor_reset(p), HP_OK);
    for (int i = starts[k]; i < starts[k + 1]; ++i) {
      const Eigen::VectorXf sample = x.row(i).transpose();
      EXPECT_EQ(hp_predictor_update(p, sample.data(), D, like.data(), C), HP_OK) << hp_last_error();
      for (int c = 0; c < C; ++c) {
        const double diff = std::abs(like[static_cast<std::size_t>(c)] - reference(i, c));
        worst = std::max(worst, diff);
        EXPECT_LE(diff, kTol) << "frame " << i << " class " << c;
      }
    }
  }
  hp_predictor_free(p);
  return worst;
}

class GraspExport : public ::testing::TestWithParam<NetworkKind> {};

TEST_P(GraspExport, RuntimeMatchesLibtorch) {
  const auto& t = test::GetTrainedGrasp(GetParam());
  // The two libtorch modes differ on these 16-frame trials (L = 6), so each is a real check.
  EXPECT_GT((t.windowed - t.streaming).cwiseAbs().maxCoeff(), 1e-4);
  // ... and the likelihoods depend on the input (not a constant the runtime could match by luck).
  const double spread = (t.windowed.colwise().maxCoeff() - t.windowed.colwise().minCoeff()).maxCoeff();
  EXPECT_GT(spread, 0.02);  // >= 2000x the tolerance
  const double w = StreamThroughCApi(t, HP_PREDICT_WINDOWED, t.windowed);
  const double s = StreamThroughCApi(t, HP_PREDICT_STREAMING, t.streaming);
  std::cout << prediction::NetworkName(GetParam()) << ": max |runtime - libtorch| windowed " << w << ", streaming " << s
            << " over " << t.data.size() << " frames (likelihood spread " << spread << ")\n";
}

INSTANTIATE_TEST_SUITE_P(Networks, GraspExport,
                         ::testing::Values(NetworkKind::kGaze, NetworkKind::kVrCombined, NetworkKind::kVrHand),
                         [](const auto& info) {
                           auto name = prediction::NetworkName(info.param);
                           std::erase(name, '-');
                           return name;
                         });

TEST(GraspExport, TemplatesFromToml) {
  const auto& t = test::GetTrainedGrasp(NetworkKind::kGaze);
  testing::TempDir dir;
  testing::WriteText(dir / "t.toml",
                     "dof_names = ['root_rz', 'index_mcp_flex']\nwraps = [1, 0]\n[poses]\n"
                     "idle = [3.1, 0.0]\ngrasp1 = [-3.1, 1.0]\ngrasp2 = [0.0, 0.5]\n");
  const GraspTemplates templates = ReadGraspTemplates(dir / "t.toml", t.weights.class_names);
  EXPECT_EQ(templates.poses(1, 1), 1.0);
  const auto data = ToRuntimeGrasp(t.weights, Provenance{}, &templates);
  EXPECT_EQ(data.templates.cols(), 3);
  testing::WriteText(dir / "bad.toml", "dof_names = ['a']\n[poses]\nidle = [1.0]\ngrasp1 = [1.0, 2.0]\ngrasp2 = [0]\n");
  try {
    ReadGraspTemplates(dir / "bad.toml", t.weights.class_names);
    ADD_FAILURE() << "accepted a pose of the wrong size";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("poses.grasp1"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("bad.toml"), std::string::npos) << e.what();
  }
  testing::WriteText(dir / "missing.toml", "dof_names = ['a']\n[poses]\nidle = [1.0]\ngrasp1 = [1.0]\n");
  EXPECT_THROW(ReadGraspTemplates(dir / "missing.toml", t.weights.class_names), InputError);
}

}  // namespace HANDPOSE_TEST_FILE_ID
}  // namespace
}  // namespace handpose::exporter
