// ONNX graph-building helpers of lib/export (onnx_graph.hpp).
#include "onnx_graph.hpp"

#include <fmt/format.h>
#include <onnx/checker.h>

#include "handpose/core/atomic_file.hpp"
#include "handpose/core/error.hpp"

namespace handpose::exporter::onnx_graph {

void AddTensor(onnx::GraphProto* g, const std::string& name, const std::vector<std::int64_t>& dims,
               const std::vector<float>& values) {
  onnx::TensorProto* t = g->add_initializer();
  t->set_name(name);
  t->set_data_type(onnx::TensorProto::FLOAT);
  for (auto d : dims) t->add_dims(d);
  for (float v : values) t->add_float_data(v);
}

void AddInt64Tensor(onnx::GraphProto* g, const std::string& name, const std::vector<std::int64_t>& dims,
                    const std::vector<std::int64_t>& values) {
  onnx::TensorProto* t = g->add_initializer();
  t->set_name(name);
  t->set_data_type(onnx::TensorProto::INT64);
  for (auto d : dims) t->add_dims(d);
  for (auto v : values) t->add_int64_data(v);
}

onnx::NodeProto* AddNode(onnx::GraphProto* g, const std::string& op, const std::vector<std::string>& in,
                         const std::vector<std::string>& out) {
  onnx::NodeProto* n = g->add_node();
  n->set_op_type(op);
  n->set_name(out[0] + "_" + op);
  for (const auto& s : in) n->add_input(s);
  for (const auto& s : out) n->add_output(s);
  return n;
}

void AddIntAttr(onnx::NodeProto* n, const std::string& name, std::int64_t v) {
  onnx::AttributeProto* a = n->add_attribute();
  a->set_name(name);
  a->set_type(onnx::AttributeProto::INT);
  a->set_i(v);
}

void AddValueInfo(onnx::ValueInfoProto* v, const std::string& name, const std::vector<std::int64_t>& dims) {
  v->set_name(name);
  auto* tt = v->mutable_type()->mutable_tensor_type();
  tt->set_elem_type(onnx::TensorProto::FLOAT);
  auto* shape = tt->mutable_shape();
  for (auto d : dims) {
    auto* dim = shape->add_dim();
    if (d == -1) dim->set_dim_param("N");
    else if (d == -2) dim->set_dim_param("T");
    else dim->set_dim_value(d);
  }
}

void AddIntsAttr(onnx::NodeProto* n, const std::string& name, const std::vector<std::int64_t>& v) {
  onnx::AttributeProto* a = n->add_attribute();
  a->set_name(name);
  a->set_type(onnx::AttributeProto::INTS);
  for (auto x : v) a->add_ints(x);
}

std::vector<float> Transposed(const std::vector<float>& m, int rows, int cols) {
  std::vector<float> t(m.size());
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < cols; ++c)
      t[static_cast<std::size_t>(c) * rows + r] = m[static_cast<std::size_t>(r) * cols + c];
  return t;
}


namespace {

// PyTorch stacks the gate blocks i, f, g, o; ONNX's LSTM wants i, o, f, c (c = PyTorch's g).
std::vector<float> OnnxGateOrder(const std::vector<float>& torch_rows, int hidden, int cols) {
  constexpr int kFromTorch[4] = {0, 3, 1, 2};
  const auto block = static_cast<std::size_t>(hidden) * static_cast<std::size_t>(cols);
  std::vector<float> out;
  out.reserve(torch_rows.size());
  for (int b : kFromTorch)
    out.insert(out.end(), torch_rows.begin() + static_cast<std::ptrdiff_t>(b * block),
               torch_rows.begin() + static_cast<std::ptrdiff_t>((b + 1) * block));
  return out;
}

}  // namespace

LstmBranch AddLstmBranch(onnx::GraphProto* g, const prediction::SequenceNetworkWeights& w, const std::string& x,
                         const std::string& h0, const std::string& c0) {
  const int D = static_cast<int>(w.mean.size());
  const int layers = static_cast<int>(w.lstm.size());
  const int H = w.lstm.back().hidden;
  for (const auto& l : w.lstm)
    if (l.hidden != H) throw Error("ONNX export: LSTM layers of different widths are not supported");
  AddTensor(g, "mean", {D}, w.mean);
  AddTensor(g, "std", {D}, w.stddev);
  AddNode(g, "Sub", {x, "mean"}, {"centred"});
  std::string z = "z";
  AddNode(g, "Div", {"centred", "std"}, {z});
  if (w.valid_channel >= 0) {
    // A frame without gaze (valid != 1) enters as zeros, whatever its other channels hold.
    AddInt64Tensor(g, "valid_index", {1}, {w.valid_channel});
    AddIntAttr(AddNode(g, "Gather", {x, "valid_index"}, {"valid"}), "axis", 2);  // N x T x 1
    AddTensor(g, "one", {}, {1.0f});
    AddTensor(g, "zero", {}, {0.0f});
    AddNode(g, "Equal", {"valid", "one"}, {"has_gaze"});
    AddNode(g, "Where", {"has_gaze", "z", "zero"}, {"z_masked"});
    z = "z_masked";
  }
  auto* to_time_major = AddNode(g, "Transpose", {z}, {"x_tnd"});  // ONNX LSTM (opset 13): T x N x D
  {
    auto* a = to_time_major->add_attribute();
    a->set_name("perm");
    a->set_type(onnx::AttributeProto::INTS);
    for (int v : {1, 0, 2}) a->add_ints(v);
  }
  AddInt64Tensor(g, "axis0", {1}, {0});
  AddInt64Tensor(g, "axis1", {1}, {1});
  std::string input = "x_tnd";
  std::vector<std::string> h_parts, c_parts;
  for (int l = 0; l < layers; ++l) {
    const auto& L = w.lstm[static_cast<std::size_t>(l)];
    const std::string p = fmt::format("lstm{}_", l);
    AddTensor(g, p + "W", {1, 4 * H, L.input}, OnnxGateOrder(L.w_ih, H, L.input));
    AddTensor(g, p + "R", {1, 4 * H, H}, OnnxGateOrder(L.w_hh, H, H));
    std::vector<float> bias = OnnxGateOrder(L.b_ih, H, 1);
    const std::vector<float> rb = OnnxGateOrder(L.b_hh, H, 1);
    bias.insert(bias.end(), rb.begin(), rb.end());
    AddTensor(g, p + "B", {1, 8 * H}, bias);
    AddInt64Tensor(g, p + "index", {1}, {l});
    AddIntAttr(AddNode(g, "Gather", {h0, p + "index"}, {p + "h0"}), "axis", 0);  // 1 x N x H
    AddIntAttr(AddNode(g, "Gather", {c0, p + "index"}, {p + "c0"}), "axis", 0);
    auto* lstm = AddNode(g, "LSTM", {input, p + "W", p + "R", p + "B", "", p + "h0", p + "c0"},
                         {p + "Y", p + "Y_h", p + "Y_c"});
    AddIntAttr(lstm, "hidden_size", H);
    AddNode(g, "Squeeze", {p + "Y", "axis1"}, {p + "out"});  // T x 1 x N x H -> T x N x H
    input = p + "out";
    h_parts.push_back(p + "Y_h");
    c_parts.push_back(p + "Y_c");
  }
  return {input, h_parts, c_parts};
}

OnnxReport CheckAndWrite(const onnx::ModelProto& m, const std::string& what, const std::filesystem::path& path) {
  try {
    onnx::checker::check_model(m);
  } catch (const std::exception& e) {
    throw Error("ONNX checker rejected the " + what + " graph: " + e.what());
  }
  std::string bytes;
  if (!m.SerializeToString(&bytes)) throw Error("ONNX: cannot serialise the model");
  WriteFileAtomic(path, bytes);
  return {kOnnxOpset, m.ir_version(), static_cast<std::int64_t>(bytes.size())};
}

}  // namespace handpose::exporter::onnx_graph
