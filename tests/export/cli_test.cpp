// handpose-export as users run it: an estimation model file -> a runtime file that the C ABI
// loads and an ONNX file; the labelling report of a PCA reduction; errors for bad input.
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "handpose/estimation/session_file.hpp"
#include "handpose_runtime.h"
#include "trained_grasp_model.hpp"
#include "trained_model.hpp"

namespace handpose::exporter {
namespace {
namespace HANDPOSE_TEST_FILE_ID {

TEST(ExportCli, WritesRuntimeFileThatTheCApiLoads) {
  const auto& t = test::GetTrained();
  testing::TempDir dir;
  estimation::WriteEstimationModel(dir / "model.h5", t.model);
  estimation::WriteSession(dir / "test.h5", t.test, Provenance{});
  auto r = testing::RunApp("handpose-export", {"--model", (dir / "model.h5").string(), "--format", "runtime", "--out",
                                               (dir / "m.hprt").string(), "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  hp_model* model = nullptr;
  ASSERT_EQ(hp_model_load((dir / "m.hprt").c_str(), &model), HP_OK) << hp_last_error();
  EXPECT_EQ(hp_model_num_dofs(model), t.model.layout.num_dofs());
  hp_model_free(model);
  auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["database_poses"], t.model.database.rows());

  r = testing::RunApp("handpose-export", {"--model", (dir / "model.h5").string(), "--out", (dir / "p.hprt").string(),
                                          "--pca-variance", "0.99", "--test-session", (dir / "test.h5").string(), "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  j = nlohmann::json::parse(r.out);
  EXPECT_GE(j["explained_variance"].get<double>(), 0.99);
  EXPECT_LT(j["database_dims"].get<int>(), t.model.layout.num_dofs());
  EXPECT_EQ(j["labelling"]["frames"], 300);
  EXPECT_LT(j["runtime_bytes"].get<int>(), static_cast<int>(std::filesystem::file_size(dir / "m.hprt")));

  r = testing::RunApp("handpose-export", {"--model", (dir / "model.h5").string(), "--format", "onnx", "--out",
                                          (dir / "m.onnx").string()});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_GT(std::filesystem::file_size(dir / "m.onnx"), 1000u);
}

TEST(ExportCli, BadInputIsAClearError) {
  const auto& t = test::GetTrained();
  testing::TempDir dir;
  testing::WriteText(dir / "not.h5", "plain text");
  auto r = testing::RunApp("handpose-export", {"--model", (dir / "not.h5").string(), "--out", (dir / "x").string()});
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.err.find("not.h5"), std::string::npos) << r.err;
  EXPECT_FALSE(std::filesystem::exists(dir / "x"));
  estimation::WriteEstimationModel(dir / "model.h5", t.model);
  r = testing::RunApp("handpose-export", {"--model", (dir / "model.h5").string(), "--out", (dir / "x").string(),
                                          "--pca-components", "3", "--pca-variance", "0.9"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("not both"), std::string::npos) << r.err;
  r = testing::RunApp("handpose-export", {"--model", (dir / "model.h5").string(), "--out", (dir / "x").string(),
                                          "--format", "torchscript"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("runtime or onnx"), std::string::npos) << r.err;
}

TEST(ExportCli, ExportsATrainedNetworkFolderInEveryFormat) {
  const auto& t = test::GetTrainedGrasp(prediction::NetworkKind::kGaze);
  testing::TempDir dir;
  testing::WriteText(dir / "templates.toml",
                     "dof_names = ['root_rz', 'index_mcp_flex']\nwraps = [1, 0]\n[poses]\n"
                     "idle = [0.0, 0.0]\ngrasp1 = [0.5, 1.2]\ngrasp2 = [-0.5, 0.4]\n");
  auto r = testing::RunApp("handpose-export", {"--model", t.dir.string(), "--checkpoint", "last", "--out",
                                               (dir / "g.hprt").string(), "--grasp-templates",
                                               (dir / "templates.toml").string(), "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["model_kind"], "grasp_prediction");
  EXPECT_EQ(j["network"], "gaze");
  EXPECT_EQ(j["bytes"].get<std::uintmax_t>(), std::filesystem::file_size(dir / "g.hprt"));
  hp_model* model = nullptr;
  ASSERT_EQ(hp_model_load((dir / "g.hprt").c_str(), &model), HP_OK) << hp_last_error();
  EXPECT_EQ(hp_model_kind(model), HP_KIND_GRASP_PREDICTION);
  EXPECT_EQ(hp_model_num_classes(model), 3);
  EXPECT_STREQ(hp_model_channel_name(model, 2), "gaze_valid");
  EXPECT_EQ(hp_model_num_dofs(model), 2);
  hp_predictor* p = nullptr;
  ASSERT_EQ(hp_predictor_create(model, HP_PREDICT_STREAMING, &p), HP_OK);
  const float sample[3] = {t.data.gaze_rel(0, 0), t.data.gaze_rel(0, 1), 1.0f};
  float like[3];
  ASSERT_EQ(hp_predictor_update(p, sample, 3, like, 3), HP_OK);
  for (int c = 0; c < 3; ++c) EXPECT_NEAR(like[c], t.streaming(0, c), 1e-5);  // the "last" checkpoint
  double pose[2];
  EXPECT_EQ(hp_predictor_grasp_pose(p, pose, 2), HP_OK);
  hp_predictor_free(p);
  hp_model_free(model);
  for (const char* format : {"onnx"}) {  // torchscript: torchscript_export_test (process starts are slow)
    r = testing::RunApp("handpose-export", {"--model", t.dir.string(), "--format", format, "--out",
                                            (dir / (std::string("g.") + format)).string()});
    ASSERT_EQ(r.exit_code, 0) << format << ": " << r.err;
    EXPECT_GT(std::filesystem::file_size(dir / (std::string("g.") + format)), 1000u);
  }
  // Bad input: templates for another class set, a folder without model.json.
  testing::WriteText(dir / "bad.toml", "dof_names = ['a']\n[poses]\nidle = [0.0]\npower = [1.0]\n");
  r = testing::RunApp("handpose-export", {"--model", t.dir.string(), "--out", (dir / "x.hprt").string(),
                                          "--grasp-templates", (dir / "bad.toml").string()});
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.err.find("bad.toml"), std::string::npos) << r.err;
  EXPECT_FALSE(std::filesystem::exists(dir / "x.hprt"));
  std::filesystem::create_directories(dir / "empty");
  r = testing::RunApp("handpose-export", {"--model", (dir / "empty").string(), "--out", (dir / "x.hprt").string()});
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.err.find("model.json"), std::string::npos) << r.err;
}

}  // namespace HANDPOSE_TEST_FILE_ID
}  // namespace
}  // namespace handpose::exporter
