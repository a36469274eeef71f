// The ONNX encoder (libonnx-written, checker-validated) runs in a real ONNX Runtime
// (npm onnxruntime-node) and reproduces lib/estimation's labelled estimates on the test
// session, within an a-priori float32 bound: 1e-5 + 4 F eps32 sum_f |c_f phi_f| per DOF.
#include <cstdlib>
#include <fstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "handpose/core/units.hpp"
#include "handpose/estimation/encoding.hpp"
#include "handpose/export/onnx_export.hpp"
#include "onnx_runtime_client.hpp"
#include "trained_model.hpp"

namespace handpose::exporter {
namespace {
namespace HANDPOSE_TEST_FILE_ID {

void CheckEncoder(estimation::Encoding encoding) {
  REQUIRE_ONNXRUNTIME_NODE();
  const auto& t = test::GetTrained(encoding);
  testing::TempDir dir;
  const OnnxReport report = WriteOnnxEncoder(t.model, dir / "encoder.onnx");
  EXPECT_EQ(report.opset, 13);
  auto est = t.model.MakeEstimator();
  const int n = t.model.layout.num_dofs();
  std::vector<float> u_all, origin_all;
  std::vector<Eigen::VectorXd> expected, bound;
  Eigen::VectorXd u(15), pose(n), phi(t.model.encoder.num_features());
  for (int i = 0; i < t.test.size(); i += 3) {
    if (t.test.touches[i].num_down() == 0) continue;
    const Eigen::Vector2d origin = estimation::BuildInput(t.test.touches[i], t.model.lifted_value_in, u);
    est.EstimateLabelled(t.test.touches[i], pose);
    expected.push_back(pose);
    estimation::ExpandFeatures(encoding, u, phi);
    const Eigen::VectorXd mag = t.model.encoder.coefficients().cwiseAbs() * phi.cwiseAbs();
    bound.push_back((1e-5 + 4.0 * phi.size() * 6e-8 * mag.array()).matrix() +
                    Eigen::VectorXd::Constant(n, 4 * 6e-8 * 2.54 * origin.cwiseAbs().maxCoeff()));
    for (int k = 0; k < 15; ++k) u_all.push_back(static_cast<float>(u[k]));
    origin_all.push_back(static_cast<float>(origin.x()));
    origin_all.push_back(static_cast<float>(origin.y()));
  }
  const int rows = static_cast<int>(expected.size());
  nlohmann::json inputs = {{"u", {{"dims", {rows, 15}}, {"data", u_all}}},
                           {"origin_in", {{"dims", {rows, 2}}, {"data", origin_all}}}};
  const nlohmann::json out = RunOrt(dir / "encoder.onnx", inputs, dir);
  ASSERT_TRUE(out.contains("pose")) << out.dump().substr(0, 300);
  EXPECT_EQ(out["pose"]["dims"], nlohmann::json({rows, n}));
  const auto data = out["pose"]["data"].get<std::vector<double>>();
  ASSERT_EQ(static_cast<int>(data.size()), rows * n);
  double worst = 0, worst_ratio = 0;
  for (int r = 0; r < rows; ++r)
    for (int d = 0; d < n; ++d) {
      double diff = data[static_cast<std::size_t>(r * n + d)] - expected[r][d];
      if (t.model.layout.wraps[d]) diff = WrapAngleRad(diff);
      worst = std::max(worst, std::abs(diff));
      worst_ratio = std::max(worst_ratio, std::abs(diff) / bound[r][d]);
      EXPECT_LE(std::abs(diff), bound[r][d]) << "row " << r << " dof " << t.model.layout.dof_names[d];
    }
  std::cout << EncodingName(encoding) << ": " << rows << " rows, max |ORT - lib/estimation| " << worst
            << ", worst fraction of the float32 bound " << worst_ratio << ", " << report.bytes << " bytes\n";
}

TEST(OnnxClient, QuadraticEncoderInOnnxRuntime) { CheckEncoder(estimation::Encoding::kQuadratic); }
TEST(OnnxClient, LinearEncoderInOnnxRuntime) { CheckEncoder(estimation::Encoding::kLinear); }
TEST(OnnxClient, CubicEncoderInOnnxRuntime) { CheckEncoder(estimation::Encoding::kCubic); }

}  // namespace HANDPOSE_TEST_FILE_ID
}  // namespace
}  // namespace handpose::exporter
