// Internal to lib/export: helpers that append initializers, nodes and value infos to an ONNX
// GraphProto, and the standardised stacked LSTM shared by the sequence and combined networks.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include <onnx/onnx_pb.h>

#include "handpose/export/onnx_export.hpp"
#include "handpose/prediction/weights.hpp"

namespace handpose::exporter::onnx_graph {

void AddTensor(onnx::GraphProto* g, const std::string& name, const std::vector<std::int64_t>& dims,
               const std::vector<float>& values);
void AddInt64Tensor(onnx::GraphProto* g, const std::string& name, const std::vector<std::int64_t>& dims,
                    const std::vector<std::int64_t>& values);
onnx::NodeProto* AddNode(onnx::GraphProto* g, const std::string& op, const std::vector<std::string>& in,
                         const std::vector<std::string>& out);
void AddIntAttr(onnx::NodeProto* n, const std::string& name, std::int64_t v);
void AddIntsAttr(onnx::NodeProto* n, const std::string& name, const std::vector<std::int64_t>& v);
// dims: -1 = "N", -2 = "T" (symbolic), else fixed.
void AddValueInfo(onnx::ValueInfoProto* v, const std::string& name, const std::vector<std::int64_t>& dims);
std::vector<float> Transposed(const std::vector<float>& m, int rows, int cols);

// x (N x T x D raw channels), h0, c0 (layers x N x H): standardisation, the gaze-validity mask,
// the layers (gates reordered to ONNX's i, o, f, c). Names of the last layer's outputs
// (T x N x H) and of each layer's final states (1 x N x H).
struct LstmBranch {
  std::string outputs;
  std::vector<std::string> h_n, c_n;
};
LstmBranch AddLstmBranch(onnx::GraphProto* g, const prediction::SequenceNetworkWeights& w, const std::string& x,
                         const std::string& h0, const std::string& c0);

// Runs the ONNX checker (its complaint becomes an Error naming `what`), then writes the
// serialised model atomically; every exporter ends this way.
OnnxReport CheckAndWrite(const onnx::ModelProto& m, const std::string& what, const std::filesystem::path& path);

}  // namespace handpose::exporter::onnx_graph
