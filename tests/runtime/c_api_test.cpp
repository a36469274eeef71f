// The C ABI: loading from file and memory, error codes and messages for bad files and
// bad calls, results equal to the C++ layer, one handle hammered from several threads.
#include <cstring>
#include <string>
#include <thread>

#include <gtest/gtest.h>

#include "handpose_runtime.h"
#include "synthetic_grasp_model.hpp"
#include "synthetic_model.hpp"
#include "testing/testing.hpp"

namespace handpose::runtime {
namespace {
namespace HANDPOSE_TEST_FILE_ID {

TEST(CApi, LoadsAndMatchesTheCxxLayer) {
  testing::TempDir dir;
  const EstimationModelData data = test::MakeModel(4, 300);
  WriteRuntimeFile((dir / "m.hprt").string(), data.ToFile());
  hp_model* model = nullptr;
  ASSERT_EQ(hp_model_load((dir / "m.hprt").c_str(), &model), HP_OK) << hp_last_error();
  EXPECT_EQ(hp_model_kind(model), HP_KIND_ESTIMATION);
  ASSERT_EQ(hp_model_num_dofs(model), 10);
  EXPECT_STREQ(hp_model_dof_name(model, 3), "root_rz");
  EXPECT_EQ(hp_model_dof_name(model, 10), nullptr);
  EXPECT_EQ(hp_model_dof_name(model, -1), nullptr);
  hp_estimator* est = nullptr;
  ASSERT_EQ(hp_estimator_create(model, &est), HP_OK);
  hp_model_free(model);  // the estimator keeps the model alive
  StreamingEstimator cxx(std::make_shared<const EstimationModel>(data));
  hp_contact c[3] = {{1, 4.0, 3.0}, {2, 5.1, 2.2}, {3, 6.0, 2.0}};
  double pose[10], ref[10];
  hp_frame_info info;
  FrameInfo ref_info;
  for (int k = 1; k <= 3; ++k) {
    ASSERT_EQ(hp_estimator_update(est, c, k, pose, 10, &info), HP_OK) << hp_last_error();
    ASSERT_EQ(cxx.Update(reinterpret_cast<const Contact*>(c), k, ref, &ref_info), Status::kOk);
    for (int d = 0; d < 10; ++d) EXPECT_EQ(pose[d], ref[d]);
    EXPECT_EQ(info.relabelled, ref_info.relabelled ? 1 : 0);
    EXPECT_EQ(info.confidence, ref_info.confidence);
    for (int i = 0; i < k; ++i) EXPECT_EQ(info.finger[i], ref_info.finger[i]);
  }
  EXPECT_STREQ(hp_last_error(), "");
  hp_estimator_free(est);
}

TEST(CApi, ErrorsHaveCodesAndMessages) {
  hp_model* model = reinterpret_cast<hp_model*>(0x1);
  EXPECT_EQ(hp_model_load("/nonexistent.hprt", &model), HP_ERR_IO);
  EXPECT_EQ(model, nullptr);
  EXPECT_NE(std::string(hp_last_error()).find("/nonexistent.hprt"), std::string::npos) << hp_last_error();
  EXPECT_EQ(hp_model_load(nullptr, &model), HP_ERR_ARGUMENT);
  const char junk[] = "not a model";
  EXPECT_EQ(hp_model_load_memory(junk, sizeof(junk), &model), HP_ERR_FORMAT);
  EXPECT_NE(std::string(hp_last_error()).find("magic"), std::string::npos);
  auto bytes = Serialize(test::MakeModel(4, 50).ToFile());
  bytes[8] = 9;  // version 9
  EXPECT_EQ(hp_model_load_memory(bytes.data(), bytes.size(), &model), HP_ERR_VERSION);
  bytes = Serialize(test::MakeModel(4, 50).ToFile());
  bytes.back() ^= 0x40;
  EXPECT_EQ(hp_model_load_memory(bytes.data(), bytes.size(), &model), HP_ERR_CHECKSUM);
  EXPECT_EQ(hp_model_load_memory(bytes.data(), 40, &model), HP_ERR_TRUNCATED);
  EXPECT_STREQ(hp_status_name(HP_ERR_CHECKSUM), "checksum mismatch");

  bytes = Serialize(test::MakeModel(4, 50).ToFile());
  ASSERT_EQ(hp_model_load_memory(bytes.data(), bytes.size(), &model), HP_OK);
  hp_estimator* est = nullptr;
  ASSERT_EQ(hp_estimator_create(model, &est), HP_OK);
  double pose[10];
  hp_contact c[6] = {};
  EXPECT_EQ(hp_estimator_update(est, c, 6, pose, 10, nullptr), HP_ERR_INPUT);
  EXPECT_NE(std::string(hp_last_error()).find("got 6"), std::string::npos);
  EXPECT_EQ(hp_estimator_update(est, c, 1, pose, 9, nullptr), HP_ERR_ARGUMENT);
  EXPECT_NE(std::string(hp_last_error()).find("expected 10"), std::string::npos);
  EXPECT_EQ(hp_estimator_update(nullptr, c, 1, pose, 10, nullptr), HP_ERR_ARGUMENT);
  EXPECT_EQ(hp_estimator_set_units(est, 7), HP_ERR_ARGUMENT);
  EXPECT_EQ(hp_estimator_set_units(est, HP_UNITS_NORMALIZED), HP_OK);
  hp_estimator_free(est);
  hp_model_free(model);
  hp_estimator_free(nullptr);
  hp_model_free(nullptr);
}

TEST(CApi, OneHandleFromManyThreadsIsSerialised) {
  const auto bytes = Serialize(test::MakeModel(4, 200).ToFile());
  hp_model* model = nullptr;
  ASSERT_EQ(hp_model_load_memory(bytes.data(), bytes.size(), &model), HP_OK);
  hp_estimator* est = nullptr;
  ASSERT_EQ(hp_estimator_create(model, &est), HP_OK);
  std::atomic<int> failures{0};
  std::vector<std::thread> threads;
  for (int t = 0; t < 4; ++t)
    threads.emplace_back([&, t] {
      double pose[10];
      for (int i = 0; i < 300; ++i) {
        hp_contact c[2] = {{t * 1000 + i / 50, 3.0 + 0.01 * i, 2.0}, {t * 1000 + 500 + i / 50, 4.0, 2.5}};
        if (hp_estimator_update(est, c, 2, pose, 10, nullptr) != HP_OK) ++failures;
        for (double v : pose)
          if (!std::isfinite(v)) ++failures;
      }
    });
  for (auto& th : threads) th.join();
  EXPECT_EQ(failures.load(), 0);
  hp_estimator_free(est);
  hp_model_free(model);
}

// hp_model_grasp_template gives back exactly what the file stores for one class; every
// refusal is HP_ERR_ARGUMENT with a message naming the problem and leaves the buffer alone.
TEST(CApi, GraspTemplateIsTheStoredPoseOfOneClass) {
  testing::TempDir dir;
  GraspModelData data = test::MakeGraspModel(21, 3, 6, 1, 4, true, true);
  // More DOFs than classes, values without short binary forms: a transposed or rounded
  // read cannot pass.
  const double written[3][4] = {{-2.75, 1.0 / 3.0, 0.125, 2e-7}, {3.1, -0.6180339887498949, 1.4142135623730951, -9.5},
                                {0.0, 2.718281828459045, -1.0 / 7.0, 42.25}};
  data.template_dof_names = {"root_rz", "index_mcp_ry", "thumb_cmc_ry", "little_pip_ry"};
  data.template_wraps = {1, 0, 0, 0};
  data.templates.resize(4, 3);
  for (int c = 0; c < 3; ++c)
    for (int d = 0; d < 4; ++d) data.templates(d, c) = written[c][d];
  WriteRuntimeFile((dir / "grasp.hprt").string(), data.ToFile());
  hp_model* grasp = nullptr;
  ASSERT_EQ(hp_model_load((dir / "grasp.hprt").c_str(), &grasp), HP_OK) << hp_last_error();
  ASSERT_EQ(hp_model_num_dofs(grasp), 4);
  ASSERT_EQ(hp_model_num_classes(grasp), 3);
  for (int c = 0; c < 3; ++c) {
    double pose[5] = {-1, -1, -1, -1, 77.0};
    ASSERT_EQ(hp_model_grasp_template(grasp, c, pose, 5), HP_OK) << hp_last_error();
    EXPECT_STREQ(hp_last_error(), "");
    for (int d = 0; d < 4; ++d) EXPECT_EQ(std::memcmp(&pose[d], &written[c][d], sizeof(double)), 0) << c << " " << d;
    EXPECT_EQ(pose[4], 77.0) << "wrote past hp_model_num_dofs()";
  }

  auto refused = [](hp_status s, const char* needle) {
    EXPECT_EQ(s, HP_ERR_ARGUMENT) << needle;
    EXPECT_NE(std::string(hp_last_error()).find(needle), std::string::npos) << hp_last_error();
  };
  double pose[4] = {5, 5, 5, 5};
  refused(hp_model_grasp_template(nullptr, 0, pose, 4), "null model");
  refused(hp_model_grasp_template(grasp, 0, nullptr, 4), "null pose buffer");
  refused(hp_model_grasp_template(grasp, -1, pose, 4), "class index -1 outside 0..2");
  refused(hp_model_grasp_template(grasp, 3, pose, 4), "class index 3 outside 0..2");
  refused(hp_model_grasp_template(grasp, 1, pose, 3), "holds 3 values, expected 4");
  for (double v : pose) EXPECT_EQ(v, 5.0) << "a refused call wrote the buffer";

  GraspModelData plain = test::MakeGraspModel(21);
  ASSERT_EQ(plain.templates.size(), 0);
  const auto plain_bytes = Serialize(plain.ToFile());
  hp_model* no_templates = nullptr;
  ASSERT_EQ(hp_model_load_memory(plain_bytes.data(), plain_bytes.size(), &no_templates), HP_OK);
  refused(hp_model_grasp_template(no_templates, 0, pose, 4), "no grasp pose templates");
  const auto est_bytes = Serialize(test::MakeModel(4, 50).ToFile());
  hp_model* est = nullptr;
  ASSERT_EQ(hp_model_load_memory(est_bytes.data(), est_bytes.size(), &est), HP_OK);
  refused(hp_model_grasp_template(est, 0, pose, 4), "got an estimation model");
  for (double v : pose) EXPECT_EQ(v, 5.0);
  hp_model_free(est);
  hp_model_free(no_templates);
  hp_model_free(grasp);
}

}  // namespace HANDPOSE_TEST_FILE_ID
}  // namespace
}  // namespace handpose::runtime
