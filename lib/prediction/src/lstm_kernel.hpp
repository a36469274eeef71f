// Whole-sequence LSTM kernels (one layer, torch::nn::LSTM semantics, gate order i, f, g, o)
// on raw row-major buffers, for the fused autograd function in fused_lstm.cpp. No libtorch
// here: the kernels are plain Eigen, compiled twice (baseline x86-64 and AVX2+FMA) and chosen
// at run time, so that the per-step GEMMs run at the core's vector width.
#pragma once

#include <cstdint>

namespace handpose::prediction::internal {

struct LstmShape {
  std::int64_t batch = 0, steps = 0, input = 0, hidden = 0;  // B, T, D, H
};

// Buffers, all row-major and dense. "time-major" = T x B x ..., the order the recurrence
// walks; x and out are batch-first (B x T x ...), as the networks use them.
template <typename Scalar>
struct LstmForwardArgs {
  const Scalar* x;       // B x T x D
  const Scalar* w_ih;    // 4H x D
  const Scalar* w_hh;    // 4H x H
  const Scalar* bias;    // 4H: b_ih + b_hh
  const Scalar* h0;      // B x H
  const Scalar* c0;      // B x H
  Scalar* out;           // B x T x H: h after every step
  Scalar* h_n;           // B x H
  Scalar* c_n;           // B x H
  // Kept for the backward pass (time-major):
  Scalar* x_tm;          // T x B x D
  Scalar* gates;         // T x B x 4H: i, f, g, o after their nonlinearities
  Scalar* cells;         // T x B x H: c_t
  Scalar* tanh_cells;    // T x B x H: tanh(c_t)
  Scalar* h_tm;          // T x B x H: h_t
};

template <typename Scalar>
struct LstmBackwardArgs {
  // The forward's inputs and kept buffers.
  const Scalar* w_ih;
  const Scalar* w_hh;
  const Scalar* h0;
  const Scalar* c0;
  const Scalar* x_tm;
  const Scalar* gates;
  const Scalar* cells;
  const Scalar* tanh_cells;
  const Scalar* h_tm;
  // Incoming gradients; null = zero.
  const Scalar* grad_out;  // B x T x H
  const Scalar* grad_h_n;  // B x H
  const Scalar* grad_c_n;  // B x H
  // Results (overwritten).
  Scalar* grad_x;      // B x T x D
  Scalar* grad_w_ih;   // 4H x D
  Scalar* grad_w_hh;   // 4H x H
  Scalar* grad_bias;   // 4H (the same for b_ih and b_hh)
  Scalar* grad_h0;     // B x H
  Scalar* grad_c0;     // B x H
  Scalar* grad_gates;  // workspace T x B x 4H: gradients of the pre-activation gates
};

template <typename Scalar>
void LstmForward(const LstmShape& s, const LstmForwardArgs<Scalar>& a);
template <typename Scalar>
void LstmBackward(const LstmShape& s, const LstmBackwardArgs<Scalar>& a);

// A dense layer on two column blocks of one input, y = [a | b] W^T + bias (b may be empty,
// in_b = 0): the head's first layer sees [image features | LSTM vector] without the
// concatenation and, in backward, without the gradient of a block that needs none (frozen
// features). W is out x (in_a + in_b), row-major as torch::nn::Linear stores it.
struct DenseShape {
  std::int64_t batch = 0, in_a = 0, in_b = 0, out = 0;
};
template <typename Scalar>
struct DenseArgs {
  const Scalar* a;     // B x in_a
  const Scalar* b;     // B x in_b (null if in_b = 0)
  const Scalar* w;     // out x (in_a + in_b)
  const Scalar* bias;  // out
  const Scalar* grad_y;  // backward: B x out
  Scalar* y;           // forward: B x out
  Scalar* grad_a;      // backward, null = not wanted
  Scalar* grad_b;      // backward, null = not wanted
  Scalar* grad_w;      // backward
  Scalar* grad_bias;   // backward
};
template <typename Scalar>
void DenseForward(const DenseShape& s, const DenseArgs<Scalar>& a);
template <typename Scalar>
void DenseBackward(const DenseShape& s, const DenseArgs<Scalar>& a);

// Which build of the kernels runs ("avx2-fma" or "baseline"), for logs and benchmarks.
const char* LstmKernelIsa();

}  // namespace handpose::prediction::internal
