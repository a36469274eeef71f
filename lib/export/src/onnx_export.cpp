#include "handpose/export/onnx_export.hpp"

#include <fmt/format.h>

#include <numbers>

#include <onnx/onnx_pb.h>

#include "handpose/core/error.hpp"
#include "handpose/core/provenance.hpp"
#include "handpose/core/units.hpp"
#include "handpose/export/grasp_export.hpp"
#include "onnx_graph.hpp"

namespace handpose::exporter {

using namespace onnx_graph;

OnnxReport WriteOnnxEncoder(const estimation::EstimationModel& model, const std::filesystem::path& path) {
  const int n = model.layout.num_dofs();
  const int degree = estimation::EncodingDegree(model.encoder.encoding());
  const int features = model.encoder.num_features();
  constexpr int kU = estimation::kNumInputs;
  onnx::ModelProto m;
  m.set_ir_version(onnx::IR_VERSION);
  m.set_producer_name("handpose-export");
  m.set_producer_version(ToolVersion());
  m.set_doc_string("handpose polynomial encoder (" + std::string(estimation::EncodingName(model.encoder.encoding())) +
                   "): u (N x 15) and origin_in (N x 2) -> pose (N x " + std::to_string(n) +
                   "); docs/runtime-format.md");
  auto* opset = m.add_opset_import();
  opset->set_domain("");
  opset->set_version(kOnnxOpset);
  auto* meta = m.add_metadata_props();
  meta->set_key("dof_names");
  std::string names;
  for (const auto& s : model.layout.dof_names) names += (names.empty() ? "" : ",") + s;
  meta->set_value(names);
  auto* lifted = m.add_metadata_props();
  lifted->set_key("lifted_value_in");
  lifted->set_value(std::to_string(model.lifted_value_in));
  onnx::GraphProto* g = m.mutable_graph();
  g->set_name("handpose_encoder");
  AddValueInfo(g->add_input(), "u", {-1, kU});
  AddValueInfo(g->add_input(), "origin_in", {-1, 2});
  AddValueInfo(g->add_output(), "pose", {-1, n});

  // phi = [1, u, (u_i u_j)_{i<=j}, (u_i u_j u_k)_{i<=j<=k}]: outer products flattened
  // row-major, the wanted entries gathered in the feature order of docs/estimation.md.
  std::vector<std::string> parts;
  AddNode(g, "Shape", {"u"}, {"u_shape"});
  AddInt64Tensor(g, "zero_index", {1}, {0});
  auto* gather_n = AddNode(g, "Gather", {"u_shape", "zero_index"}, {"batch"});
  AddIntAttr(gather_n, "axis", 0);
  AddInt64Tensor(g, "one_dim", {1}, {1});
  AddIntAttr(AddNode(g, "Concat", {"batch", "one_dim"}, {"ones_shape"}), "axis", 0);
  auto* cof = AddNode(g, "ConstantOfShape", {"ones_shape"}, {"ones"});
  {
    auto* a = cof->add_attribute();
    a->set_name("value");
    a->set_type(onnx::AttributeProto::TENSOR);
    auto* t = a->mutable_t();
    t->set_data_type(onnx::TensorProto::FLOAT);
    t->add_dims(1);
    t->add_float_data(1.0f);
  }
  parts = {"ones", "u"};
  if (degree >= 2) {
    AddInt64Tensor(g, "axis2", {1}, {2});
    AddInt64Tensor(g, "axis1", {1}, {1});
    AddNode(g, "Unsqueeze", {"u", "axis2"}, {"u_col"});   // N x 15 x 1
    AddNode(g, "Unsqueeze", {"u", "axis1"}, {"u_row"});   // N x 1 x 15
    AddNode(g, "Mul", {"u_col", "u_row"}, {"outer2"});    // N x 15 x 15
    AddInt64Tensor(g, "shape2", {2}, {0, kU * kU});
    AddNode(g, "Reshape", {"outer2", "shape2"}, {"outer2_flat"});
    std::vector<std::int64_t> idx;
    for (int i = 0; i < kU; ++i)
      for (int j = i; j < kU; ++j) idx.push_back(i * kU + j);
    AddInt64Tensor(g, "index2", {static_cast<std::int64_t>(idx.size())}, idx);
    AddIntAttr(AddNode(g, "Gather", {"outer2_flat", "index2"}, {"quad"}), "axis", 1);
    parts.push_back("quad");
  }
  if (degree >= 3) {
    AddInt64Tensor(g, "shape2b", {3}, {0, kU * kU, 1});
    AddNode(g, "Reshape", {"outer2", "shape2b"}, {"outer2_col"});  // N x 225 x 1
    AddNode(g, "Mul", {"outer2_col", "u_row"}, {"outer3"});        // N x 225 x 15
    AddInt64Tensor(g, "shape3", {2}, {0, kU * kU * kU});
    AddNode(g, "Reshape", {"outer3", "shape3"}, {"outer3_flat"});
    std::vector<std::int64_t> idx;
    for (int i = 0; i < kU; ++i)
      for (int j = i; j < kU; ++j)
        for (int k = j; k < kU; ++k) idx.push_back((i * kU + j) * kU + k);
    AddInt64Tensor(g, "index3", {static_cast<std::int64_t>(idx.size())}, idx);
    AddIntAttr(AddNode(g, "Gather", {"outer3_flat", "index3"}, {"cubic"}), "axis", 1);
    parts.push_back("cubic");
  }
  AddIntAttr(AddNode(g, "Concat", parts, {"phi"}), "axis", 1);
  // coefficients^T (F x n), float32.
  std::vector<float> ct(static_cast<std::size_t>(features) * n);
  for (int f = 0; f < features; ++f)
    for (int d = 0; d < n; ++d) ct[static_cast<std::size_t>(f) * n + d] = static_cast<float>(model.encoder.coefficients()(d, f));
  AddTensor(g, "coefficients_t", {features, n}, ct);
  AddNode(g, "MatMul", {"phi", "coefficients_t"}, {"raw"});
  // Wrap the wrapping DOFs: a - mask * 2 pi * floor((a + pi) / 2 pi), i.e. into [-pi, pi).
  std::vector<float> mask(static_cast<std::size_t>(n), 0.0f);
  for (int d = 0; d < n; ++d) mask[static_cast<std::size_t>(d)] = model.layout.wraps[d] ? 1.0f : 0.0f;
  AddTensor(g, "wrap_mask_2pi", {n}, [&] {
    std::vector<float> v(mask);
    for (auto& x : v) x *= static_cast<float>(2 * std::numbers::pi);
    return v;
  }());
  AddTensor(g, "pi", {1}, {static_cast<float>(std::numbers::pi)});
  AddTensor(g, "inv_2pi", {1}, {static_cast<float>(1.0 / (2 * std::numbers::pi))});
  AddNode(g, "Add", {"raw", "pi"}, {"shifted"});
  AddNode(g, "Mul", {"shifted", "inv_2pi"}, {"turns"});
  AddNode(g, "Floor", {"turns"}, {"whole_turns"});
  AddNode(g, "Mul", {"whole_turns", "wrap_mask_2pi"}, {"wrap_offset"});
  AddNode(g, "Sub", {"raw", "wrap_offset"}, {"relative"});
  // Translation invariance undone: root_tx/ty += origin (in) * 2.54.
  std::vector<float> lift(2 * static_cast<std::size_t>(n), 0.0f);
  lift[static_cast<std::size_t>(model.layout.root_tx)] = static_cast<float>(kCmPerInch);
  lift[static_cast<std::size_t>(n + model.layout.root_ty)] = static_cast<float>(kCmPerInch);
  AddTensor(g, "origin_to_pose", {2, n}, lift);
  AddNode(g, "MatMul", {"origin_in", "origin_to_pose"}, {"origin_cm"});
  AddNode(g, "Add", {"relative", "origin_cm"}, {"pose"});

  return onnx_graph::CheckAndWrite(m, "encoder", path);
}

OnnxReport WriteOnnxGrasp(const prediction::SequenceNetworkWeights& w, const std::filesystem::path& path) {
  const int D = static_cast<int>(w.mean.size());
  const int layers = static_cast<int>(w.lstm.size());
  const int H = w.lstm.back().hidden;
  const int C = static_cast<int>(w.class_names.size());
  for (const auto& l : w.lstm)
    if (l.hidden != H) throw Error("ONNX export: LSTM layers of different widths are not supported");
  onnx::ModelProto m;
  m.set_ir_version(onnx::IR_VERSION);
  m.set_producer_name("handpose-export");
  m.set_producer_version(ToolVersion());
  m.set_doc_string(fmt::format("handpose {} grasp network: x (N x T x {} raw channels), h0/c0 ({} x N x {}) -> "
                               "likelihoods (N x {}), step_likelihoods, h_n, c_n; docs/runtime-format.md",
                               prediction::NetworkName(w.kind), D, layers, H, C));
  auto* opset = m.add_opset_import();
  opset->set_domain("");
  opset->set_version(kOnnxOpset);
  const auto join = [](const std::vector<std::string>& v) {
    std::string s;
    for (const auto& x : v) s += (s.empty() ? "" : ",") + x;
    return s;
  };
  const std::pair<std::string, std::string> props[] = {
      {"network", prediction::NetworkName(w.kind)},
      {"class_names", join(w.class_names)},
      {"channel_names", join(w.channel_names)},
      {"sequence_length", std::to_string(w.sequence_length)}};
  for (const auto& [k, v] : props) {
    auto* p = m.add_metadata_props();
    p->set_key(k);
    p->set_value(v);
  }
  onnx::GraphProto* g = m.mutable_graph();
  g->set_name("handpose_grasp");
  AddValueInfo(g->add_input(), "x", {-1, -2, D});
  AddValueInfo(g->add_input(), "h0", {layers, -1, H});
  AddValueInfo(g->add_input(), "c0", {layers, -1, H});
  AddValueInfo(g->add_output(), "likelihoods", {-1, C});
  AddValueInfo(g->add_output(), "step_likelihoods", {-1, -2, C});
  AddValueInfo(g->add_output(), "h_n", {layers, -1, H});
  AddValueInfo(g->add_output(), "c_n", {layers, -1, H});

  const LstmBranch branch = AddLstmBranch(g, w, "x", "h0", "c0");
  const std::string input = branch.outputs;
  const std::vector<std::string>& h_parts = branch.h_n;
  const std::vector<std::string>& c_parts = branch.c_n;
  AddIntAttr(AddNode(g, "Concat", h_parts, {"h_n"}), "axis", 0);
  AddIntAttr(AddNode(g, "Concat", c_parts, {"c_n"}), "axis", 0);
  auto* to_batch_major = AddNode(g, "Transpose", {input}, {"hidden_ntd"});  // N x T x H
  {
    auto* a = to_batch_major->add_attribute();
    a->set_name("perm");
    a->set_type(onnx::AttributeProto::INTS);
    for (int v : {1, 0, 2}) a->add_ints(v);
  }
  // The head on every step's hidden state (MatMul broadcasts over N x T); the last step of
  // the last layer is Y_h.
  AddNode(g, "Squeeze", {h_parts.back(), "axis0"}, {"hidden_last"});  // N x H
  for (const std::string& which : {std::string("step"), std::string("last")}) {
    std::string a = which == "step" ? "hidden_ntd" : "hidden_last";
    for (std::size_t l = 0; l < w.head.size(); ++l) {
      const auto& d = w.head[l];
      const std::string p = fmt::format("dense{}_", l);
      if (which == "step") {
        AddTensor(g, p + "weight_t", {d.input, d.output}, Transposed(d.weight, d.output, d.input));
        AddTensor(g, p + "bias", {d.output}, d.bias);
      }
      AddNode(g, "MatMul", {a, p + "weight_t"}, {which + "_" + p + "mm"});
      AddNode(g, "Add", {which + "_" + p + "mm", p + "bias"}, {which + "_" + p + "out"});
      a = which + "_" + p + "out";
      if (l + 1 < w.head.size()) {
        AddNode(g, "Relu", {a}, {a + "_relu"});
        a += "_relu";
      }
    }
    AddIntAttr(AddNode(g, "Softmax", {a}, {which == "step" ? "step_likelihoods" : "likelihoods"}), "axis", -1);
  }

  return onnx_graph::CheckAndWrite(m, "grasp network", path);
}

}  // namespace handpose::exporter
