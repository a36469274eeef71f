// A drop-in for torch::nn::LSTM (unidirectional, batch_first, no dropout) whose forward and
// backward through time are one autograd node per layer running the whole-sequence kernels of
// lstm_kernel.hpp. At the thesis sizes (H = 64, batch 32, L = 50) torch::nn::LSTM's time goes
// to per-step dispatch and allocation, not arithmetic; here a layer is a handful of GEMMs and
// element-wise loops over preallocated buffers. Parameters, their names (weight_ih_l0,
// weight_hh_l0, bias_ih_l0, bias_hh_l0, ...), shapes, gate order (i, f, g, o) and their
// initialisation (including the RNG draws) are torch::nn::LSTM's, so checkpoints, the
// exporters and seeds carry over unchanged.
#pragma once

#include <torch/torch.h>

namespace handpose::prediction::internal {

struct FusedLstmImpl : torch::nn::Module {
  FusedLstmImpl(std::int64_t input, std::int64_t hidden, std::int64_t layers);
  // seq: B x T x D (float or double), state: (h0, c0), each layers x B x H.
  // Returns (B x T x H outputs of the last layer, (h_n, c_n)), as torch::nn::LSTM does.
  std::tuple<torch::Tensor, std::tuple<torch::Tensor, torch::Tensor>> forward(
      const torch::Tensor& seq, const std::tuple<torch::Tensor, torch::Tensor>& state);

  std::int64_t input_size, hidden_size, num_layers;
  std::vector<torch::Tensor> w_ih, w_hh, b_ih, b_hh;  // per layer
};
TORCH_MODULE(FusedLstm);

// [a | b] weight^T + bias with weight and bias a torch::nn::Linear's (out x (A + B), out), as
// one autograd node on the same kernels; b may be undefined (a alone). The backward skips the
// gradient of a block that does not require one (frozen image features), which the
// concatenate-then-Linear form always computes.
torch::Tensor FusedLinear(const torch::Tensor& a, const torch::Tensor& b, const torch::Tensor& weight,
                          const torch::Tensor& bias);

}  // namespace handpose::prediction::internal
