// TorchScript export: a torch::jit::Module holding the weights as parameters and a forward
// define()d in TorchScript over aten::lstm, the kernel torch::nn::LSTM itself calls, so the
// reloaded module computes what lib/prediction's network computes.
#include <fmt/format.h>
#include <torch/script.h>

#include "handpose/core/atomic_file.hpp"
#include "handpose/core/error.hpp"
#include "handpose/export/grasp_export.hpp"

namespace handpose::exporter {

namespace {

torch::Tensor Tensor(const std::vector<float>& v, std::vector<std::int64_t> shape) {
  return torch::from_blob(const_cast<float*>(v.data()), shape, torch::kFloat32).clone();
}

}  // namespace

std::int64_t WriteTorchScriptGrasp(const prediction::SequenceNetworkWeights& w, const std::filesystem::path& path) {
  const auto D = static_cast<std::int64_t>(w.mean.size());
  torch::jit::Module m("HandposeGraspNetwork");
  m.register_parameter("mean", Tensor(w.mean, {D}), false);
  m.register_parameter("std", Tensor(w.stddev, {D}), false);
  std::string params;
  for (std::size_t l = 0; l < w.lstm.size(); ++l) {
    const auto& L = w.lstm[l];
    const std::int64_t g = 4 * L.hidden;
    m.register_parameter(fmt::format("w_ih_l{}", l), Tensor(L.w_ih, {g, L.input}), false);
    m.register_parameter(fmt::format("w_hh_l{}", l), Tensor(L.w_hh, {g, L.hidden}), false);
    m.register_parameter(fmt::format("b_ih_l{}", l), Tensor(L.b_ih, {g}), false);
    m.register_parameter(fmt::format("b_hh_l{}", l), Tensor(L.b_hh, {g}), false);
    params += fmt::format("{}self.w_ih_l{}, self.w_hh_l{}, self.b_ih_l{}, self.b_hh_l{}", l ? ", " : "", l, l, l, l);
  }
  std::string head_last, head_step;
  for (std::size_t l = 0; l < w.head.size(); ++l) {
    const auto& d = w.head[l];
    m.register_parameter(fmt::format("dense{}_weight", l), Tensor(d.weight, {d.output, d.input}), false);
    m.register_parameter(fmt::format("dense{}_bias", l), Tensor(d.bias, {d.output}), false);
    const bool relu = l + 1 < w.head.size();
    for (const auto& [var, out] :
         std::initializer_list<std::pair<const char*, std::string*>>{{"a", &head_last}, {"s", &head_step}})
      *out += fmt::format("        {} = torch.matmul({}, self.dense{}_weight.t()) + self.dense{}_bias\n{}", var, var, l, l,
                          relu ? fmt::format("        {} = torch.relu({})\n", var, var) : "");
  }
  m.register_attribute("class_names", c10::ListType::ofStrings(), c10::List<std::string>(w.class_names));
  m.register_attribute("channel_names", c10::ListType::ofStrings(), c10::List<std::string>(w.channel_names));
  m.register_attribute("sequence_length", c10::IntType::get(), static_cast<std::int64_t>(w.sequence_length));
  const std::string mask =
      w.valid_channel < 0
          ? ""
          : fmt::format("        z = torch.where(x[:, :, {0}:{1}] == 1.0, z, torch.zeros_like(z))\n", w.valid_channel,
                        w.valid_channel + 1);
  const std::string source = fmt::format(R"(
    def forward(self, x, h0, c0):
        z = (x - self.mean) / self.std
{mask}        y, h_n, c_n = torch.lstm(z, [h0, c0], [{params}], True, {layers}, 0.0, False, False, True)
        a = h_n[{last}]
{head_last}        s = y
{head_step}        return torch.softmax(a, 1), torch.softmax(s, 2), h_n, c_n
)",
                                         fmt::arg("mask", mask), fmt::arg("params", params),
                                         fmt::arg("layers", w.lstm.size()), fmt::arg("last", w.lstm.size() - 1),
                                         fmt::arg("head_last", head_last), fmt::arg("head_step", head_step));
  try {
    m.define(source);
    AtomicOutput out(path);
    m.save(out.temp_path().string());
    out.Commit();
  } catch (const c10::Error& e) {
    throw Error(fmt::format("{}: TorchScript export failed: {}", path.string(), e.what_without_backtrace()));
  }
  return static_cast<std::int64_t>(std::filesystem::file_size(path));
}

}  // namespace handpose::exporter
