// Gaze and VR networks exported to ONNX (libonnx-written, checker-validated; the LSTM op with
// gates reordered to i, o, f, c) run in a real ONNX Runtime (npm onnxruntime-node) and
// reproduce libtorch's likelihoods: streaming over two calls with the states passed on, and
// windowed. Tolerance 1e-5 absolute per likelihood. Invalid gaze frames carry 1e6 in x, y.
#include <gtest/gtest.h>

#include "handpose/export/grasp_export.hpp"
#include "onnx_runtime_client.hpp"
#include "trained_grasp_model.hpp"

namespace handpose::exporter {
namespace {
namespace HANDPOSE_TEST_FILE_ID {

using prediction::NetworkKind;

test::Tensor FromJson(const nlohmann::json& j) {
  return {j.at("dims").get<std::vector<std::int64_t>>(), j.at("data").get<std::vector<float>>()};
}

class OnnxGrasp : public ::testing::TestWithParam<NetworkKind> {};

TEST_P(OnnxGrasp, OnnxRuntimeMatchesLibtorch) {
  REQUIRE_ONNXRUNTIME_NODE();
  const auto& t = test::GetTrainedGrasp(GetParam());
  testing::TempDir dir;
  const OnnxReport report = WriteOnnxGrasp(t.weights, dir / "net.onnx");
  EXPECT_EQ(report.opset, 13);
  const auto run = [&](const test::Tensor& x, const test::Tensor& h0, const test::Tensor& c0) {
    const nlohmann::json inputs = {{"x", {{"dims", x.dims}, {"data", x.data}}},
                                   {"h0", {{"dims", h0.dims}, {"data", h0.data}}},
                                   {"c0", {{"dims", c0.dims}, {"data", c0.data}}}};
    const nlohmann::json out = RunOrt(dir / "net.onnx", inputs, dir);
    EXPECT_EQ(out["input_names"], nlohmann::json({"x", "h0", "c0"}));
    test::ExportedOutputs o;
    if (!out.contains("likelihoods")) {
      ADD_FAILURE() << out.dump().substr(0, 300);
      return o;
    }
    o.likelihoods = FromJson(out["likelihoods"]);
    o.step_likelihoods = FromJson(out["step_likelihoods"]);
    o.h_n = FromJson(out["h_n"]);
    o.c_n = FromJson(out["c_n"]);
    return o;
  };
  const double worst = test::CheckExported(t, 1e6f, run, 1e-5);
  std::cout << prediction::NetworkName(GetParam()) << ": max |ONNX Runtime - libtorch| " << worst << ", "
            << report.bytes << " bytes\n";
}

INSTANTIATE_TEST_SUITE_P(Networks, OnnxGrasp, ::testing::Values(NetworkKind::kGaze, NetworkKind::kVrCombined),
                         [](const auto& info) {
                           auto name = prediction::NetworkName(info.param);
                           std::erase(name, '-');
                           return name;
                         });

}  // namespace HANDPOSE_TEST_FILE_ID
}  // namespace
}  // namespace handpose::exporter
