#include "handpose/runtime/grasp_model.hpp"

#include <cmath>

#include "model_records.hpp"

namespace handpose::runtime {

namespace {

constexpr int kMaxLayers = 8;
constexpr int kMaxWidth = 4096;
constexpr int kMaxWindow = 100000;

std::int64_t Int(const RuntimeFile& f, const std::string& name, std::int64_t lo, std::int64_t hi) {
  const std::int64_t v = f.Get(name, DType::kI64, {}).i64[0];
  if (v < lo || v > hi) Bad(f, name, std::to_string(lo) + ".." + std::to_string(hi), std::to_string(v));
  return v;
}

std::vector<float> FloatsRowMajor(const MatrixRf& m) { return {m.data(), m.data() + m.size()}; }
std::vector<float> FloatsOf(const Eigen::VectorXf& v) { return {v.data(), v.data() + v.size()}; }
std::uint64_t U(Eigen::Index n) { return static_cast<std::uint64_t>(n); }

MatrixRf Matrix(const RuntimeFile& f, const std::string& name, std::uint64_t rows, std::uint64_t cols) {
  const auto& v = f.Get(name, DType::kF32, {rows, cols}).f32;
  MatrixRf m = Eigen::Map<const MatrixRf>(v.data(), static_cast<Eigen::Index>(rows), static_cast<Eigen::Index>(cols));
  if (!m.allFinite()) Bad(f, name, "finite values", "NaN/inf");
  return m;
}

Eigen::VectorXf Vector(const RuntimeFile& f, const std::string& name, std::uint64_t n) {
  const auto& v = f.Get(name, DType::kF32, {n}).f32;
  Eigen::VectorXf out = Eigen::Map<const Eigen::VectorXf>(v.data(), static_cast<Eigen::Index>(n));
  if (!out.allFinite()) Bad(f, name, "finite values", "NaN/inf");
  return out;
}

std::string Layer(int l) { return "lstm/" + std::to_string(l) + "/"; }
std::string Dense(int l) { return "dense/" + std::to_string(l) + "/"; }

}  // namespace

RuntimeFile GraspModelData::ToFile() const {
  RuntimeFile f;
  f.kind = ModelKind::kGraspPrediction;
  f.Put("format", std::vector<std::string>{"handpose.runtime.grasp_prediction"});
  f.Put("network", std::vector<std::string>{network});
  f.Put("classes/names", class_names);
  f.Put("input/channel_names", channel_names);
  f.Put("input/mean", FloatsOf(mean), {U(mean.size())});
  f.Put("input/std", FloatsOf(stddev), {U(stddev.size())});
  f.Put("input/valid_channel", std::vector<std::int64_t>{valid_channel}, {});
  f.Put("window/length", std::vector<std::int64_t>{sequence_length}, {});
  f.Put("lstm/layers", std::vector<std::int64_t>{static_cast<std::int64_t>(lstm.size())}, {});
  f.Put("lstm/gate_order", std::vector<std::string>{"ifgo"});
  for (std::size_t l = 0; l < lstm.size(); ++l) {
    const auto& L = lstm[l];
    const std::string p = Layer(static_cast<int>(l));
    f.Put(p + "w_ih", FloatsRowMajor(L.w_ih), {U(L.w_ih.rows()), U(L.w_ih.cols())});
    f.Put(p + "w_hh", FloatsRowMajor(L.w_hh), {U(L.w_hh.rows()), U(L.w_hh.cols())});
    f.Put(p + "b_ih", FloatsOf(L.b_ih), {U(L.b_ih.size())});
    f.Put(p + "b_hh", FloatsOf(L.b_hh), {U(L.b_hh.size())});
  }
  f.Put("dense/layers", std::vector<std::int64_t>{static_cast<std::int64_t>(dense.size())}, {});
  for (std::size_t l = 0; l < dense.size(); ++l) {
    const std::string p = Dense(static_cast<int>(l));
    f.Put(p + "weight", FloatsRowMajor(dense[l].weight), {U(dense[l].weight.rows()), U(dense[l].weight.cols())});
    f.Put(p + "bias", FloatsOf(dense[l].bias), {U(dense[l].bias.size())});
  }
  if (templates.size() != 0) {
    const auto n = U(templates.rows());
    f.Put("templates/dof_names", template_dof_names);
    f.Put("templates/dof_wraps", template_wraps, {n});
    // Row-major classes x n_dof: one pose per row.
    std::vector<double> poses;
    for (Eigen::Index c = 0; c < templates.cols(); ++c)
      for (Eigen::Index d = 0; d < templates.rows(); ++d) poses.push_back(templates(d, c));
    f.Put("templates/poses", poses, {U(templates.cols()), n});
  }
  f.Put("provenance", provenance);
  return f;
}

std::string GraspModelData::Check() const {
  const auto D = mean.size();
  if (channel_names.empty() || static_cast<Eigen::Index>(channel_names.size()) != D || stddev.size() != D)
    return "input: channel names, mean and std of one size";
  for (Eigen::Index c = 0; c < D; ++c)
    if (!std::isfinite(mean[c]) || !(stddev[c] > 0) || !std::isfinite(stddev[c]))
      return "input: finite means and positive stds (channel " + std::to_string(c) + ")";
  if (valid_channel < -1 || valid_channel >= D) return "input/valid_channel: -1 or a channel index";
  if (class_names.size() < 2) return "classes/names: at least 2 classes";
  if (sequence_length < 1 || sequence_length > kMaxWindow) return "window/length: 1.." + std::to_string(kMaxWindow);
  if (lstm.empty() || lstm.size() > kMaxLayers) return "lstm/layers: 1.." + std::to_string(kMaxLayers);
  Eigen::Index in = D;
  for (std::size_t l = 0; l < lstm.size(); ++l) {
    const auto& L = lstm[l];
    const Eigen::Index h = L.w_hh.cols();
    if (h < 1 || h > kMaxWidth || L.w_hh.rows() != 4 * h || L.w_ih.rows() != 4 * h || L.w_ih.cols() != in ||
        L.b_ih.size() != 4 * h || L.b_hh.size() != 4 * h)
      return "lstm/" + std::to_string(l) + ": w_ih 4H x " + std::to_string(in) + ", w_hh 4H x H, biases 4H";
    in = h;
  }
  if (dense.empty() || dense.size() > kMaxLayers) return "dense/layers: 1.." + std::to_string(kMaxLayers);
  for (std::size_t l = 0; l < dense.size(); ++l) {
    const auto& d = dense[l];
    if (d.weight.cols() != in || d.weight.rows() < 1 || d.weight.rows() > kMaxWidth || d.bias.size() != d.weight.rows())
      return "dense/" + std::to_string(l) + ": weight (out x " + std::to_string(in) + "), bias (out)";
    in = d.weight.rows();
  }
  if (in != static_cast<Eigen::Index>(class_names.size()))
    return "dense/" + std::to_string(dense.size() - 1) + ": " + std::to_string(class_names.size()) + " outputs (one per class)";
  if (templates.size() != 0) {
    if (templates.cols() != static_cast<Eigen::Index>(class_names.size()) ||
        templates.rows() != static_cast<Eigen::Index>(template_dof_names.size()) ||
        template_wraps.size() != template_dof_names.size())
      return "templates: one pose per class over templates/dof_names";
    if (!templates.allFinite()) return "templates/poses: finite values";
    for (auto w : template_wraps)
      if (w > 1) return "templates/dof_wraps: 0 or 1";
  }
  return "";
}

GraspModelData GraspModelData::FromFile(const RuntimeFile& f) {
  if (f.kind != ModelKind::kGraspPrediction)
    throw RuntimeError(Status::kKind, f.source + ": expected a grasp-prediction model (kind 2), got an estimation model");
  if (OneString(f, "format") != "handpose.runtime.grasp_prediction")
    Bad(f, "format", "'handpose.runtime.grasp_prediction'", "'" + OneString(f, "format") + "'");
  GraspModelData m;
  m.network = OneString(f, "network");
  if (m.network != "gaze" && m.network != "vr-hand" && m.network != "vr-gaze" && m.network != "vr-combined")
    Bad(f, "network", "gaze, vr-hand, vr-gaze or vr-combined", "'" + m.network + "'");
  m.class_names = f.Get("classes/names", DType::kStrings, {0}).strings;
  if (m.class_names.size() < 2 || m.class_names.size() > kMaxWidth)
    Bad(f, "classes/names", "2.." + std::to_string(kMaxWidth) + " classes", std::to_string(m.class_names.size()));
  m.channel_names = f.Get("input/channel_names", DType::kStrings, {0}).strings;
  const auto D = static_cast<std::uint64_t>(m.channel_names.size());
  if (D < 1 || D > kMaxWidth) Bad(f, "input/channel_names", "1.." + std::to_string(kMaxWidth) + " channels", std::to_string(D));
  m.mean = Vector(f, "input/mean", D);
  m.stddev = Vector(f, "input/std", D);
  m.valid_channel = static_cast<int>(Int(f, "input/valid_channel", -1, static_cast<std::int64_t>(D) - 1));
  m.sequence_length = static_cast<int>(Int(f, "window/length", 1, kMaxWindow));
  if (OneString(f, "lstm/gate_order") != "ifgo") Bad(f, "lstm/gate_order", "'ifgo'", "'" + OneString(f, "lstm/gate_order") + "'");
  const int layers = static_cast<int>(Int(f, "lstm/layers", 1, kMaxLayers));
  std::uint64_t in = D;
  for (int l = 0; l < layers; ++l) {
    const std::string p = Layer(l);
    const Record& w_hh = f.Get(p + "w_hh", DType::kF32, {0, 0});
    const std::uint64_t h = w_hh.shape[1];
    if (h < 1 || h > kMaxWidth || w_hh.shape[0] != 4 * h) Bad(f, p + "w_hh", "4H x H", std::to_string(w_hh.shape[0]) + " x " + std::to_string(h));
    LstmLayerData L;
    L.w_hh = Matrix(f, p + "w_hh", 4 * h, h);
    L.w_ih = Matrix(f, p + "w_ih", 4 * h, in);
    L.b_ih = Vector(f, p + "b_ih", 4 * h);
    L.b_hh = Vector(f, p + "b_hh", 4 * h);
    m.lstm.push_back(std::move(L));
    in = h;
  }
  const int dense_layers = static_cast<int>(Int(f, "dense/layers", 1, kMaxLayers));
  for (int l = 0; l < dense_layers; ++l) {
    const std::string p = Dense(l);
    const Record& w = f.Get(p + "weight", DType::kF32, {0, in});
    const std::uint64_t out = w.shape[0];
    if (out < 1 || out > kMaxWidth) Bad(f, p + "weight", "1.." + std::to_string(kMaxWidth) + " rows", std::to_string(out));
    DenseLayerData d;
    d.weight = Matrix(f, p + "weight", out, in);
    d.bias = Vector(f, p + "bias", out);
    m.dense.push_back(std::move(d));
    in = out;
  }
  if (f.Has("templates/poses")) {
    m.template_dof_names = f.Get("templates/dof_names", DType::kStrings, {0}).strings;
    const auto n = static_cast<std::uint64_t>(m.template_dof_names.size());
    m.template_wraps = f.Get("templates/dof_wraps", DType::kU8, {n}).u8;
    const auto& poses = f.Get("templates/poses", DType::kF64, {m.class_names.size(), n}).f64;
    m.templates.resize(static_cast<Eigen::Index>(n), static_cast<Eigen::Index>(m.class_names.size()));
    for (Eigen::Index c = 0; c < m.templates.cols(); ++c)
      for (Eigen::Index d = 0; d < m.templates.rows(); ++d)
        m.templates(d, c) = poses[static_cast<std::size_t>(c) * n + static_cast<std::size_t>(d)];
  }
  m.provenance = f.Get("provenance", DType::kStrings, {0}).strings;
  if (const std::string why = m.Check(); !why.empty()) throw RuntimeError(Status::kFormat, f.source + ": " + why);
  return m;
}

GraspModel::GraspModel(GraspModelData data) : data_(std::move(data)) {
  if (const std::string why = data_.Check(); !why.empty()) throw RuntimeError(Status::kFormat, "grasp model: " + why);
  input_bias_ = data_.lstm[0].b_ih + data_.lstm[0].b_hh;
}

std::shared_ptr<const GraspModel> GraspModel::Load(const std::string& path) {
  return std::make_shared<const GraspModel>(GraspModelData::FromFile(ReadRuntimeFile(path)));
}

std::shared_ptr<const GraspModel> GraspModel::FromBytes(const unsigned char* bytes, std::size_t size, const std::string& source) {
  return std::make_shared<const GraspModel>(GraspModelData::FromFile(Parse(bytes, size, source)));
}

}  // namespace handpose::runtime
