// Gaze and VR networks exported as TorchScript, reloaded with torch::jit::load, reproduce
// lib/prediction's likelihoods (same aten::lstm kernel: tolerance 1e-6) in the windowed and
// the streaming (states passed between calls) use; invalid gaze frames carry NaN in x, y.
#include <gtest/gtest.h>
#include <torch/script.h>

#include "handpose/export/grasp_export.hpp"
#include "trained_grasp_model.hpp"

namespace handpose::exporter {
namespace {
namespace HANDPOSE_TEST_FILE_ID {

using prediction::NetworkKind;

torch::Tensor ToTorch(const test::Tensor& t) {
  return torch::from_blob(const_cast<float*>(t.data.data()), t.dims, torch::kFloat32).clone();
}
test::Tensor FromTorch(const torch::Tensor& t) {
  const auto c = t.contiguous();
  return {c.sizes().vec(), {c.data_ptr<float>(), c.data_ptr<float>() + c.numel()}};
}

class TorchScriptGrasp : public ::testing::TestWithParam<NetworkKind> {};

TEST_P(TorchScriptGrasp, ReloadedModuleMatchesLibtorch) {
  const auto& t = test::GetTrainedGrasp(GetParam());
  testing::TempDir dir;
  const auto bytes = WriteTorchScriptGrasp(t.weights, dir / "net.pt");
  EXPECT_GT(bytes, 1000);
  torch::jit::Module m = torch::jit::load((dir / "net.pt").string());
  m.eval();
  const auto names = m.attr("class_names").toListRef();
  ASSERT_EQ(names.size(), t.weights.class_names.size());
  EXPECT_EQ(names[1].toStringRef(), t.weights.class_names[1]);
  EXPECT_EQ(m.attr("sequence_length").toInt(), t.weights.sequence_length);
  const auto run = [&](const test::Tensor& x, const test::Tensor& h0, const test::Tensor& c0) {
    torch::NoGradGuard no_grad;
    const auto out = m.forward({ToTorch(x), ToTorch(h0), ToTorch(c0)}).toTuple()->elements();
    return test::ExportedOutputs{FromTorch(out[0].toTensor()), FromTorch(out[1].toTensor()), FromTorch(out[2].toTensor()),
                                 FromTorch(out[3].toTensor())};
  };
  const double worst = test::CheckExported(t, std::nanf(""), run, 1e-6);
  std::cout << prediction::NetworkName(GetParam()) << ": max |TorchScript - libtorch| " << worst << ", " << bytes
            << " bytes\n";
}

INSTANTIATE_TEST_SUITE_P(Networks, TorchScriptGrasp, ::testing::Values(NetworkKind::kGaze, NetworkKind::kVrCombined),
                         [](const auto& info) {
                           auto name = prediction::NetworkName(info.param);
                           std::erase(name, '-');
                           return name;
                         });

}  // namespace HANDPOSE_TEST_FILE_ID
}  // namespace
}  // namespace handpose::exporter
