#include "handpose/export/grasp_export.hpp"

#include <algorithm>
#include <cmath>

#include <fmt/format.h>
#include <toml++/toml.h>

#include "handpose/core/atomic_file.hpp"
#include "handpose/core/error.hpp"

namespace handpose::exporter {

namespace {

runtime::MatrixRf Matrix(const std::vector<float>& v, int rows, int cols) {
  return Eigen::Map<const runtime::MatrixRf>(v.data(), rows, cols);
}
Eigen::VectorXf Vector(const std::vector<float>& v) {
  return Eigen::Map<const Eigen::VectorXf>(v.data(), static_cast<Eigen::Index>(v.size()));
}

std::vector<double> Numbers(const toml::node* node, const std::string& file, const std::string& key) {
  const auto* array = node ? node->as_array() : nullptr;
  if (array == nullptr) throw InputError::At(file, key, "an array of numbers", node ? "another type" : "nothing");
  std::vector<double> out;
  for (std::size_t i = 0; i < array->size(); ++i) {
    const auto v = (*array)[i].value<double>();
    if (!v || !std::isfinite(*v)) throw InputError::At(file, fmt::format("{}[{}]", key, i), "a finite number", "another value");
    out.push_back(*v);
  }
  return out;
}

}  // namespace

GraspTemplates ReadGraspTemplates(const std::filesystem::path& path, const std::vector<std::string>& class_names) {
  const std::string file = path.string();
  toml::table table;
  try {
    table = toml::parse(ReadFile(path), file);
  } catch (const toml::parse_error& e) {
    throw InputError::At(file, fmt::format("line {}", e.source().begin.line), "TOML", std::string(e.description()));
  }
  GraspTemplates t;
  const auto* names = table["dof_names"].as_array();
  if (names == nullptr || names->empty()) throw InputError::At(file, "dof_names", "a non-empty array of strings", "nothing");
  for (std::size_t i = 0; i < names->size(); ++i) {
    const auto s = (*names)[i].value<std::string>();
    if (!s) throw InputError::At(file, fmt::format("dof_names[{}]", i), "a string", "another type");
    t.dof_names.push_back(*s);
  }
  const auto n = t.dof_names.size();
  t.wraps.assign(n, 0);
  if (table.contains("wraps")) {
    const auto w = Numbers(table.get("wraps"), file, "wraps");
    if (w.size() != n) throw InputError::At(file, "wraps", fmt::format("{} values (one per DOF)", n), std::to_string(w.size()));
    for (std::size_t d = 0; d < n; ++d) {
      if (w[d] != 0 && w[d] != 1) throw InputError::At(file, fmt::format("wraps[{}]", d), "0 or 1", fmt::format("{}", w[d]));
      t.wraps[d] = static_cast<std::uint8_t>(w[d]);
    }
  }
  const auto* poses = table["poses"].as_table();
  if (poses == nullptr) throw InputError::At(file, "poses", "a table with one pose per class", "nothing");
  t.poses.resize(static_cast<Eigen::Index>(n), static_cast<Eigen::Index>(class_names.size()));
  for (std::size_t c = 0; c < class_names.size(); ++c) {
    const std::string key = "poses." + class_names[c];
    const auto v = Numbers(poses->get(class_names[c]), file, key);
    if (v.size() != n) throw InputError::At(file, key, fmt::format("{} values (one per DOF)", n), std::to_string(v.size()));
    for (std::size_t d = 0; d < n; ++d) t.poses(static_cast<Eigen::Index>(d), static_cast<Eigen::Index>(c)) = v[d];
  }
  for (const auto& [key, node] : *poses) {
    (void)node;
    if (std::find(class_names.begin(), class_names.end(), std::string(key.str())) == class_names.end())
      throw InputError::At(file, "poses." + std::string(key.str()), "a class of the model", "an unknown class");
  }
  return t;
}

runtime::GraspModelData ToRuntimeGrasp(const prediction::SequenceNetworkWeights& w, const Provenance& provenance,
                                       const GraspTemplates* templates) {
  runtime::GraspModelData d;
  d.network = prediction::NetworkName(w.kind);
  d.class_names = w.class_names;
  d.channel_names = w.channel_names;
  d.mean = Vector(w.mean);
  d.stddev = Vector(w.stddev);
  d.valid_channel = w.valid_channel;
  d.sequence_length = w.sequence_length;
  for (const auto& l : w.lstm) {
    runtime::LstmLayerData L;
    L.w_ih = Matrix(l.w_ih, 4 * l.hidden, l.input);
    L.w_hh = Matrix(l.w_hh, 4 * l.hidden, l.hidden);
    L.b_ih = Vector(l.b_ih);
    L.b_hh = Vector(l.b_hh);
    d.lstm.push_back(std::move(L));
  }
  for (const auto& l : w.head) d.dense.push_back({Matrix(l.weight, l.output, l.input), Vector(l.bias)});
  if (templates != nullptr) {
    d.template_dof_names = templates->dof_names;
    d.template_wraps = templates->wraps;
    d.templates = templates->poses;
  }
  d.provenance = {"tool=" + provenance.tool, "tool_version=" + provenance.tool_version,
                  "git_commit=" + provenance.git_commit, "created_utc=" + provenance.created_utc};
  for (const InputHash& in : provenance.inputs) d.provenance.push_back("input=" + in.path + " sha256=" + in.sha256);
  if (const std::string why = d.Check(); !why.empty()) throw Error("grasp model export: " + why);
  return d;
}

}  // namespace handpose::exporter
