// Export of the gaze and VR grasp-prediction networks (thesis §6.5.2, §7.2; lib/prediction):
// to the runtime format (kind 2, docs/runtime-format.md), to ONNX (the `LSTM` op, gates
// reordered from PyTorch's i, f, g, o to ONNX's i, o, f, c; states as explicit inputs) and to
// TorchScript (a torch::jit::Module with a define()d forward over aten::lstm). All three take
// raw per-frame channels and apply the model's standardisation themselves.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "handpose/core/provenance.hpp"
#include "handpose/export/onnx_export.hpp"
#include "handpose/prediction/weights.hpp"
#include "handpose/runtime/grasp_model.hpp"

namespace handpose::exporter {

// Per-class hand poses for §8's pre-animated grasps: column c = class c (idle included).
struct GraspTemplates {
  std::vector<std::string> dof_names;
  std::vector<std::uint8_t> wraps;  // 1: an angle blended on the circle
  Eigen::MatrixXd poses;            // n_dof x classes
};
// TOML: `dof_names = [...]`, optional `wraps = [0/1...]`, and a table `[poses]` with one array
// per class name of the model (`idle = [...]`, ...). InputError naming the file and key.
GraspTemplates ReadGraspTemplates(const std::filesystem::path& path, const std::vector<std::string>& class_names);

runtime::GraspModelData ToRuntimeGrasp(const prediction::SequenceNetworkWeights& weights, const Provenance& provenance,
                                       const GraspTemplates* templates = nullptr);

// ONNX (opset 13). Inputs: `x` (N x T x D raw channels, float), `h0`, `c0` (layers x N x H).
// Outputs: `likelihoods` (N x C, after the last step), `step_likelihoods` (N x T x C, after
// every step), `h_n`, `c_n` (layers x N x H). Windowed use: T = the window, zero states;
// streaming use: T = 1 and the previous call's h_n, c_n. Validated with onnx::checker.
OnnxReport WriteOnnxGrasp(const prediction::SequenceNetworkWeights& weights, const std::filesystem::path& path);

// TorchScript: forward(x, h0, c0) -> (likelihoods, step_likelihoods, h_n, c_n) as above;
// the module also holds `class_names` and `channel_names`. Reload with torch::jit::load.
std::int64_t WriteTorchScriptGrasp(const prediction::SequenceNetworkWeights& weights, const std::filesystem::path& path);

}  // namespace handpose::exporter
