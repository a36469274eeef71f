#include "fused_lstm.hpp"

#include <cmath>

#include <fmt/format.h>

#include "handpose/core/error.hpp"
#include "lstm_kernel.hpp"

namespace handpose::prediction::internal {

namespace {

using torch::autograd::AutogradContext;
using torch::autograd::variable_list;

template <typename S>
const S* Ptr(const torch::Tensor& t) {
  return t.defined() ? t.data_ptr<S>() : nullptr;
}
template <typename S>
S* Out(torch::Tensor& t) {
  return t.data_ptr<S>();
}

// One layer over the whole sequence. Inputs: x (B x T x D), w_ih, w_hh, b_ih, b_hh, h0, c0
// (B x H); outputs: out (B x T x H), h_n, c_n.
struct FusedLstmLayer : torch::autograd::Function<FusedLstmLayer> {
  static variable_list forward(AutogradContext* ctx, const torch::Tensor& x_in, const torch::Tensor& w_ih,
                               const torch::Tensor& w_hh, const torch::Tensor& b_ih, const torch::Tensor& b_hh,
                               const torch::Tensor& h0_in, const torch::Tensor& c0_in) {
    const auto x = x_in.contiguous();
    const auto h0 = h0_in.contiguous(), c0 = c0_in.contiguous();
    const LstmShape s{x.size(0), x.size(1), x.size(2), w_hh.size(1)};
    const auto opt = x.options();
    const auto bias = (b_ih + b_hh).contiguous();
    auto out = torch::empty({s.batch, s.steps, s.hidden}, opt);
    auto h_n = torch::empty({s.batch, s.hidden}, opt), c_n = torch::empty({s.batch, s.hidden}, opt);
    auto x_tm = torch::empty({s.steps, s.batch, s.input}, opt);
    auto gates = torch::empty({s.steps, s.batch, 4 * s.hidden}, opt);
    auto cells = torch::empty({s.steps, s.batch, s.hidden}, opt);
    auto tanh_cells = torch::empty_like(cells), h_tm = torch::empty_like(cells);
    const auto wi = w_ih.contiguous(), wh = w_hh.contiguous();
    auto run = [&](auto zero) {
      using S = decltype(zero);
      LstmForward<S>(s, {Ptr<S>(x), Ptr<S>(wi), Ptr<S>(wh), Ptr<S>(bias), Ptr<S>(h0), Ptr<S>(c0), Out<S>(out),
                         Out<S>(h_n), Out<S>(c_n), Out<S>(x_tm), Out<S>(gates), Out<S>(cells), Out<S>(tanh_cells),
                         Out<S>(h_tm)});
    };
    if (x.scalar_type() == torch::kFloat32) run(float{});
    else run(double{});
    ctx->save_for_backward({wi, wh, h0, c0, x_tm, gates, cells, tanh_cells, h_tm});
    return {out, h_n, c_n};
  }

  static variable_list backward(AutogradContext* ctx, variable_list grads) {
    const auto saved = ctx->get_saved_variables();
    const auto& wi = saved[0];
    const auto& wh = saved[1];
    const auto& h0 = saved[2];
    const auto& c0 = saved[3];
    const auto& x_tm = saved[4];
    const LstmShape s{x_tm.size(1), x_tm.size(0), x_tm.size(2), wh.size(1)};
    const auto opt = x_tm.options();
    torch::Tensor g_out, g_h, g_c;
    if (grads[0].defined()) g_out = grads[0].contiguous();
    if (grads[1].defined()) g_h = grads[1].contiguous();
    if (grads[2].defined()) g_c = grads[2].contiguous();
    auto gx = torch::empty({s.batch, s.steps, s.input}, opt);
    auto gwi = torch::empty_like(wi), gwh = torch::empty_like(wh);
    auto gb = torch::empty({4 * s.hidden}, opt);
    auto gh0 = torch::empty_like(h0), gc0 = torch::empty_like(c0);
    auto work = torch::empty({s.steps, s.batch, 4 * s.hidden}, opt);
    auto run = [&](auto zero) {
      using S = decltype(zero);
      LstmBackward<S>(s, {Ptr<S>(wi), Ptr<S>(wh), Ptr<S>(h0), Ptr<S>(c0), Ptr<S>(x_tm), Ptr<S>(saved[5]),
                          Ptr<S>(saved[6]), Ptr<S>(saved[7]), Ptr<S>(saved[8]), Ptr<S>(g_out), Ptr<S>(g_h),
                          Ptr<S>(g_c), Out<S>(gx), Out<S>(gwi), Out<S>(gwh), Out<S>(gb), Out<S>(gh0), Out<S>(gc0),
                          Out<S>(work)});
    };
    if (x_tm.scalar_type() == torch::kFloat32) run(float{});
    else run(double{});
    return {gx, gwi, gwh, gb, gb.clone(), gh0, gc0};
  }
};

struct FusedDense : torch::autograd::Function<FusedDense> {
  static torch::Tensor forward(AutogradContext* ctx, const torch::Tensor& a_in, const torch::Tensor& b_in,
                               const torch::Tensor& w_in, const torch::Tensor& bias_in) {
    const auto a = a_in.contiguous(), w = w_in.contiguous(), bias = bias_in.contiguous();
    const auto b = b_in.defined() ? b_in.contiguous() : b_in;
    const DenseShape s{a.size(0), a.size(1), b.defined() ? b.size(1) : 0, w.size(0)};
    auto y = torch::empty({s.batch, s.out}, a.options());
    auto run = [&](auto zero) {
      using S = decltype(zero);
      DenseForward<S>(s, {Ptr<S>(a), Ptr<S>(b), Ptr<S>(w), Ptr<S>(bias), nullptr, Out<S>(y), nullptr, nullptr,
                          nullptr, nullptr});
    };
    if (a.scalar_type() == torch::kFloat32) run(float{});
    else run(double{});
    ctx->save_for_backward({a, b, w});
    ctx->saved_data["grad_a"] = a_in.requires_grad();
    ctx->saved_data["grad_b"] = b_in.defined() && b_in.requires_grad();
    return y;
  }

  static variable_list backward(AutogradContext* ctx, variable_list grads) {
    const auto saved = ctx->get_saved_variables();
    const auto& a = saved[0];
    const auto& b = saved[1];
    const auto& w = saved[2];
    const auto dy = grads[0].contiguous();
    const DenseShape s{a.size(0), a.size(1), b.defined() ? b.size(1) : 0, w.size(0)};
    torch::Tensor ga, gb;
    if (ctx->saved_data["grad_a"].toBool()) ga = torch::empty_like(a);
    if (ctx->saved_data["grad_b"].toBool()) gb = torch::empty_like(b);
    auto gw = torch::empty_like(w), gbias = torch::empty({s.out}, w.options());
    auto run = [&](auto zero) {
      using S = decltype(zero);
      DenseBackward<S>(s, {Ptr<S>(a), Ptr<S>(b), Ptr<S>(w), nullptr, Ptr<S>(dy), nullptr,
                           ga.defined() ? Out<S>(ga) : nullptr, gb.defined() ? Out<S>(gb) : nullptr, Out<S>(gw),
                           Out<S>(gbias)});
    };
    if (a.scalar_type() == torch::kFloat32) run(float{});
    else run(double{});
    return {ga, gb, gw, gbias};
  }
};

}  // namespace

torch::Tensor FusedLinear(const torch::Tensor& a, const torch::Tensor& b, const torch::Tensor& weight,
                          const torch::Tensor& bias) {
  const std::int64_t in = a.size(1) + (b.defined() ? b.size(1) : 0);
  if (a.dim() != 2 || (b.defined() && (b.dim() != 2 || b.size(0) != a.size(0))) || weight.dim() != 2 ||
      weight.size(1) != in || bias.dim() != 1 || bias.size(0) != weight.size(0) ||
      (b.defined() && b.scalar_type() != a.scalar_type()) || weight.scalar_type() != a.scalar_type() ||
      (a.scalar_type() != torch::kFloat32 && a.scalar_type() != torch::kFloat64))
    throw Error(fmt::format("fused linear: inputs of {} float columns in all for a {} x {} weight", in,
                            weight.size(0), weight.size(1)));
  // An autograd input cannot be undefined: "no second block" is a B x 0 one.
  return FusedDense::apply(a, b.defined() ? b : torch::empty({a.size(0), 0}, a.options()), weight, bias);
}

FusedLstmImpl::FusedLstmImpl(std::int64_t input, std::int64_t hidden, std::int64_t layers)
    : input_size(input), hidden_size(hidden), num_layers(layers) {
  // Registration order and the uniform(-1/sqrt(H), 1/sqrt(H)) draws in parameters() order are
  // torch::nn::LSTM's (RNNImplBase::reset / reset_parameters), so one seed gives both modules
  // the same weights (checked in tests/prediction/fused_lstm_test.cpp).
  for (std::int64_t l = 0; l < layers; ++l) {
    const auto in = l == 0 ? input : hidden;
    w_ih.push_back(register_parameter(fmt::format("weight_ih_l{}", l), torch::empty({4 * hidden, in})));
    w_hh.push_back(register_parameter(fmt::format("weight_hh_l{}", l), torch::empty({4 * hidden, hidden})));
    b_ih.push_back(register_parameter(fmt::format("bias_ih_l{}", l), torch::empty({4 * hidden})));
    b_hh.push_back(register_parameter(fmt::format("bias_hh_l{}", l), torch::empty({4 * hidden})));
  }
  const double bound = 1.0 / std::sqrt(static_cast<double>(hidden));
  torch::NoGradGuard no_grad;
  for (auto& p : parameters()) p.uniform_(-bound, bound);
}

std::tuple<torch::Tensor, std::tuple<torch::Tensor, torch::Tensor>> FusedLstmImpl::forward(
    const torch::Tensor& seq, const std::tuple<torch::Tensor, torch::Tensor>& state) {
  const auto& [h0, c0] = state;
  if (seq.dim() != 3 || seq.size(2) != input_size || seq.size(1) < 1)
    throw Error(fmt::format("fused LSTM: expected a B x T x {} sequence with T >= 1, got {} dimensions", input_size,
                            seq.dim()));
  if (seq.scalar_type() != torch::kFloat32 && seq.scalar_type() != torch::kFloat64)
    throw Error("fused LSTM: expected float or double input");
  const std::vector<std::int64_t> state_shape = {num_layers, seq.size(0), hidden_size};
  if (h0.sizes() != state_shape || c0.sizes() != state_shape)
    throw Error(fmt::format("fused LSTM: expected initial states {} x {} x {}", num_layers, seq.size(0), hidden_size));
  torch::Tensor x = seq;
  std::vector<torch::Tensor> h_n, c_n;
  for (std::int64_t l = 0; l < num_layers; ++l) {
    const auto r = FusedLstmLayer::apply(x, w_ih[l], w_hh[l], b_ih[l], b_hh[l], h0[l], c0[l]);
    x = r[0];
    h_n.push_back(r[1]);
    c_n.push_back(r[2]);
  }
  return {x, {torch::stack(h_n), torch::stack(c_n)}};
}

}  // namespace handpose::prediction::internal
