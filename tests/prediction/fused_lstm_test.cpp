// The fused LSTM against torch::nn::LSTM: the same initial weights from one seed, the same
// outputs and, in double precision, the same gradients (1e-10 relative) for random shapes;
// and training every LSTM network for 3 epochs with either kernel gives the same loss curve.
#include <gtest/gtest.h>

#include <random>

#include <fmt/format.h>

#include "fused_lstm.hpp"
#include "handpose/core/error.hpp"
#include "handpose/prediction/train.hpp"
#include "testing/testing.hpp"
#include "toy_grasps.hpp"

namespace handpose::prediction {
namespace {
namespace HANDPOSE_TEST_FILE_ID {

using internal::FusedLstm;

// max |a - b| / max |b| (0 when both vanish): a norm-wise relative error, not element-wise,
// so entries that are near zero by cancellation do not dominate.
double RelativeError(const torch::Tensor& a, const torch::Tensor& b) {
  const double scale = b.abs().max().item<double>();
  const double diff = (a - b).abs().max().item<double>();
  return scale == 0 ? diff : diff / scale;
}

torch::nn::LSTM Reference(std::int64_t input, std::int64_t hidden, std::int64_t layers) {
  return torch::nn::LSTM(torch::nn::LSTMOptions(input, hidden).num_layers(layers).batch_first(true));
}

TEST(FusedLstm, SameSeedSameInitialWeightsAndNames) {
  for (const auto& [d, h, l] : {std::tuple<int, int, int>{3, 64, 1}, {27, 16, 2}, {1, 5, 3}}) {
    torch::manual_seed(11);
    auto ref = Reference(d, h, l);
    torch::manual_seed(11);
    FusedLstm fused(d, h, l);
    const auto rp = ref->named_parameters(), fp = fused->named_parameters();
    ASSERT_EQ(rp.size(), fp.size());
    for (std::size_t k = 0; k < rp.size(); ++k) {
      EXPECT_EQ(rp[k].key(), fp[k].key());
      ASSERT_EQ(rp[k].value().sizes(), fp[k].value().sizes()) << rp[k].key();
      EXPECT_TRUE(torch::equal(rp[k].value(), fp[k].value())) << rp[k].key();
    }
  }
}

struct Shape {
  std::int64_t batch, steps, input, hidden, layers;
  bool use_final_state;  // the loss also depends on h_n, c_n (else their gradients are undefined)
};

void CompareGradients(const Shape& s, std::uint64_t seed) {
  SCOPED_TRACE(fmt::format("B {} T {} D {} H {} layers {} final state {}", s.batch, s.steps, s.input, s.hidden,
                           s.layers, s.use_final_state));
  torch::manual_seed(static_cast<std::int64_t>(seed));
  auto ref = Reference(s.input, s.hidden, s.layers);
  ref->to(torch::kFloat64);
  FusedLstm fused(s.input, s.hidden, s.layers);
  fused->to(torch::kFloat64);
  {
    torch::NoGradGuard no_grad;
    const auto rp = ref->named_parameters();
    for (auto& p : fused->named_parameters()) p.value().copy_(rp[p.key()] * 1.5);  // beyond the init range
  }
  const auto opt = torch::TensorOptions().dtype(torch::kFloat64);
  const auto x = torch::randn({s.batch, s.steps, s.input}, opt) * 2;
  const auto h0 = torch::randn({s.layers, s.batch, s.hidden}, opt) * 0.5;
  const auto c0 = torch::randn({s.layers, s.batch, s.hidden}, opt);
  const auto w_out = torch::randn({s.batch, s.steps, s.hidden}, opt);
  const auto w_h = torch::randn({s.layers, s.batch, s.hidden}, opt), w_c = torch::randn({s.layers, s.batch, s.hidden}, opt);

  struct Result {
    torch::Tensor out, h_n, c_n, gx, gh0, gc0;
    std::vector<torch::Tensor> gparams;
  };
  auto run = [&](torch::nn::Module& module, auto&& forward) {
    Result r;
    auto xi = x.clone().requires_grad_(), hi = h0.clone().requires_grad_(), ci = c0.clone().requires_grad_();
    module.zero_grad();
    const auto [out, state] = forward(xi, std::make_tuple(hi, ci));
    r.out = out;
    r.h_n = std::get<0>(state);
    r.c_n = std::get<1>(state);
    auto loss = (out * w_out).sum();
    if (s.use_final_state) loss = loss + (r.h_n * w_h).sum() + (r.c_n * w_c).sum();
    loss.backward();
    r.gx = xi.grad();
    r.gh0 = hi.grad();
    r.gc0 = ci.grad();
    for (auto& p : module.parameters()) r.gparams.push_back(p.grad());
    return r;
  };
  // The reference gets the same (scaled) weights.
  {
    torch::NoGradGuard no_grad;
    for (auto& p : ref->parameters()) p.mul_(1.5);
  }
  const auto a = run(*fused, [&](auto& xi, auto st) { return fused->forward(xi, st); });
  const auto b = run(*ref, [&](auto& xi, auto st) { return ref->forward(xi, st); });
  constexpr double kTol = 1e-10;
  EXPECT_LT(RelativeError(a.out, b.out), kTol);
  EXPECT_LT(RelativeError(a.h_n, b.h_n), kTol);
  EXPECT_LT(RelativeError(a.c_n, b.c_n), kTol);
  EXPECT_LT(RelativeError(a.gx, b.gx), kTol);
  EXPECT_LT(RelativeError(a.gh0, b.gh0), kTol);
  EXPECT_LT(RelativeError(a.gc0, b.gc0), kTol);
  ASSERT_EQ(a.gparams.size(), b.gparams.size());
  const auto names = ref->named_parameters().keys();
  for (std::size_t k = 0; k < a.gparams.size(); ++k) {
    ASSERT_TRUE(a.gparams[k].defined()) << names[k];
    EXPECT_GT(b.gparams[k].abs().max().item<double>(), 0) << names[k];  // the comparison is not vacuous
    EXPECT_LT(RelativeError(a.gparams[k], b.gparams[k]), kTol) << names[k];
  }
}

TEST(FusedLstm, DoubleGradientsEqualTorchLstmOnRandomShapes) {
  // The thesis size, edge sizes (one step, one sample, H = 1) and random ones.
  std::vector<Shape> shapes = {{32, 50, 3, 64, 1, false}, {1, 1, 1, 1, 1, true},  {5, 1, 4, 3, 2, true},
                               {1, 17, 27, 8, 1, true},   {7, 13, 27, 20, 2, false}, {3, 4, 2, 33, 3, true}};
  std::mt19937_64 rng(2024);
  auto pick = [&](int lo, int hi) { return std::uniform_int_distribution<int>(lo, hi)(rng); };
  for (int k = 0; k < 6; ++k)
    shapes.push_back({pick(1, 12), pick(1, 30), pick(1, 30), pick(1, 40), pick(1, 2), pick(0, 1) == 1});
  std::uint64_t seed = 1;
  for (const auto& s : shapes) CompareGradients(s, seed++);
}

TEST(FusedLstm, FloatOutputsMatchTorchLstm) {
  torch::manual_seed(5);
  auto ref = Reference(3, 64, 1);
  torch::manual_seed(5);
  FusedLstm fused(3, 64, 1);
  const auto x = torch::randn({32, 50, 3});
  const auto z = torch::zeros({1, 32, 64});
  torch::NoGradGuard no_grad;
  const auto a = std::get<0>(fused->forward(x, {z, z}));
  const auto b = std::get<0>(ref->forward(x, std::make_tuple(z, z)));
  EXPECT_LT(RelativeError(a, b), 1e-5);
}

TEST(FusedLinear, DoubleGradientsEqualCatThenLinear) {
  const auto opt = torch::TensorOptions().dtype(torch::kFloat64);
  for (const auto& [batch, in_a, in_b, out] :
       {std::tuple<int, int, int, int>{32, 4096, 64, 256}, {1, 1, 0, 1}, {7, 5, 3, 2}, {3, 17, 0, 9}}) {
    SCOPED_TRACE(fmt::format("B {} A {} B {} out {}", batch, in_a, in_b, out));
    for (const bool frozen_a : {false, true}) {
      torch::manual_seed(batch + in_a);
      const auto a = torch::randn({batch, in_a}, opt), b = torch::randn({batch, in_b}, opt);
      const auto w = torch::randn({out, in_a + in_b}, opt), bias = torch::randn({out}, opt);
      const auto gy = torch::randn({batch, out}, opt);
      auto run = [&](bool fused) {
        auto ai = a.clone().requires_grad_(!frozen_a), bi = b.clone().requires_grad_();
        auto wi = w.clone().requires_grad_(), bi_ = bias.clone().requires_grad_();
        const auto y = fused ? internal::FusedLinear(ai, in_b > 0 ? bi : torch::Tensor(), wi, bi_)
                             : torch::nn::functional::linear(in_b > 0 ? torch::cat({ai, bi}, 1) : ai, wi, bi_);
        (y * gy).sum().backward();
        return std::vector<torch::Tensor>{y, ai.grad(), in_b > 0 ? bi.grad() : torch::Tensor(), wi.grad(), bi_.grad()};
      };
      const auto f = run(true), r = run(false);
      for (std::size_t k = 0; k < f.size(); ++k) {
        ASSERT_EQ(f[k].defined(), r[k].defined()) << k;  // no gradient for a frozen block
        if (f[k].defined()) {
          EXPECT_LT(RelativeError(f[k], r[k]), 1e-12) << k;
        }
      }
    }
  }
}

TEST(FusedLstm, RejectsBadShapes) {
  FusedLstm fused(3, 4, 1);
  const auto z = torch::zeros({1, 2, 4});
  EXPECT_THROW(fused->forward(torch::zeros({2, 5, 2}), {z, z}), Error);          // D
  EXPECT_THROW(fused->forward(torch::zeros({2, 5, 3}), {z, torch::zeros({1, 3, 4})}), Error);  // state
  EXPECT_THROW(fused->forward(torch::zeros({2, 5, 3}, torch::kInt64), {z, z}), Error);
}

// Three epochs of each network on the toy set with the fused kernel and with
// torch::nn::LSTM: same seed, same data order, same initial weights, so the loss curves may
// differ only by float rounding (different summation orders) amplified by training.
class SameCurve : public ::testing::TestWithParam<NetworkKind> {};

TEST_P(SameCurve, ThreeEpochsFusedEqualTorchLstm) {
  const NetworkKind kind = GetParam();
  testing::ToyOptions toy;
  toy.images = UsesImages(kind);
  toy.vr = kind == NetworkKind::kVrHand || kind == NetworkKind::kVrGaze || kind == NetworkKind::kVrCombined;
  toy.gaze = !toy.vr;
  toy.frames = 24;
  const auto data = testing::ToyGrasps(toy);
  NetworkConfig c = DefaultConfig(kind);
  c.sequence_length = 10;  // windows shorter than 10 at every trial start: variable lengths
  c.lstm_hidden = 16;
  c.dense = {16};
  c.image_size = 8;
  c.small_channels = {4};
  c.batch_size = 8;
  c.epochs = 3;
  // The toy images separate the classes at once: a smaller rate keeps the combined loss
  // away from 0, where a relative comparison would say nothing.
  c.learning_rate = UsesImages(kind) ? 0.002 : 0.05;
  testing::TempDir tmp;
  std::vector<EpochMetrics> curves[2];
  for (int k = 0; k < 2; ++k) {
    TrainOptions o;
    o.config = c;
    o.config.lstm_kernel = k == 0 ? "fused" : "torch";
    o.out_dir = tmp / o.config.lstm_kernel;
    o.seed = 9;
    o.show_progress = false;
    curves[k] = TrainNetwork(o, data, &data).history;
  }
  ASSERT_EQ(curves[0].size(), 3u);
  ASSERT_EQ(curves[1].size(), 3u);
  for (int e = 0; e < 3; ++e) {
    EXPECT_NEAR(curves[0][e].train_loss, curves[1][e].train_loss, 1e-4 * curves[1][e].train_loss) << "epoch " << e + 1;
    EXPECT_NEAR(curves[0][e].val_loss, curves[1][e].val_loss, 1e-4 * curves[1][e].val_loss) << "epoch " << e + 1;
  }
  // Training moved: the comparison is between two changing curves, not two copies of the start.
  EXPECT_LT(curves[1][2].train_loss, 0.95 * curves[1][0].train_loss);
  // Either model folder loads under the other kernel: same parameter names.
  const auto model = LoadTrainedModel(tmp / "torch", "last");
  const auto like = Predict(model, data);
  EXPECT_EQ(like.rows(), data.size());
}

// The hand network has no LSTM but its head runs on the fused dense kernel too.
INSTANTIATE_TEST_SUITE_P(Networks, SameCurve,
                         ::testing::Values(NetworkKind::kHand, NetworkKind::kGaze, NetworkKind::kCombined, NetworkKind::kVrHand,
                                           NetworkKind::kVrGaze, NetworkKind::kVrCombined),
                         [](const auto& info) {
                           auto name = NetworkName(info.param);
                           std::erase(name, '-');
                           return name;
                         });

}  // namespace HANDPOSE_TEST_FILE_ID
}  // namespace
}  // namespace handpose::prediction
