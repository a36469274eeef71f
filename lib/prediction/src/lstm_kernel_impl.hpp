// The body of the whole-sequence LSTM kernels (lstm_kernel.hpp), included once per
// instruction set inside a namespace of its own (HANDPOSE_LSTM_ISA_NAMESPACE). Every buffer
// is allocated by the caller or once per call: the recurrence itself allocates nothing, and
// each step is one GEMM (B x H times H x 4H forward, B x 4H times 4H x H backward) plus
// element-wise work; the input projection and the weight gradients are one GEMM each over
// all T x B rows.
#include <Eigen/Core>

#include "lstm_kernel.hpp"

namespace handpose::prediction::internal::HANDPOSE_LSTM_ISA_NAMESPACE {

template <typename S>
using Mat = Eigen::Matrix<S, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
template <typename S>
using MapM = Eigen::Map<Mat<S>>;
template <typename S>
using CMapM = Eigen::Map<const Mat<S>>;
// One time step of a batch-first B x T x K buffer: B rows, T x K apart.
template <typename S>
using StepM = Eigen::Map<Mat<S>, 0, Eigen::OuterStride<>>;
template <typename S>
using CStepM = Eigen::Map<const Mat<S>, 0, Eigen::OuterStride<>>;

template <typename S>
void Forward(const LstmShape& s, const LstmForwardArgs<S>& a) {
  const Eigen::Index B = s.batch, T = s.steps, D = s.input, H = s.hidden, G = 4 * H;
  for (Eigen::Index t = 0; t < T; ++t)
    MapM<S>(a.x_tm + t * B * D, B, D) = CStepM<S>(a.x + t * D, B, D, Eigen::OuterStride<>(T * D));
  MapM<S> gates(a.gates, T * B, G);
  gates.noalias() = CMapM<S>(a.x_tm, T * B, D) * CMapM<S>(a.w_ih, G, D).transpose();
  gates.rowwise() += Eigen::Map<const Eigen::Matrix<S, 1, Eigen::Dynamic>>(a.bias, G);
  const CMapM<S> w_hh(a.w_hh, G, H);
  for (Eigen::Index t = 0; t < T; ++t) {
    const S* h_prev = t == 0 ? a.h0 : a.h_tm + (t - 1) * B * H;
    const S* c_prev = t == 0 ? a.c0 : a.cells + (t - 1) * B * H;
    MapM<S> g(a.gates + t * B * G, B, G);
    g.noalias() += CMapM<S>(h_prev, B, H) * w_hh.transpose();
    auto ga = g.array();
    ga.leftCols(2 * H) = ga.leftCols(2 * H).logistic();  // i, f
    ga.middleCols(2 * H, H) = ga.middleCols(2 * H, H).tanh();
    ga.rightCols(H) = ga.rightCols(H).logistic();
    MapM<S> c(a.cells + t * B * H, B, H);
    c.array() = ga.middleCols(H, H) * CMapM<S>(c_prev, B, H).array() + ga.leftCols(H) * ga.middleCols(2 * H, H);
    MapM<S> tc(a.tanh_cells + t * B * H, B, H);
    tc.array() = c.array().tanh();
    MapM<S> h(a.h_tm + t * B * H, B, H);
    h.array() = ga.rightCols(H) * tc.array();
    StepM<S>(a.out + t * H, B, H, Eigen::OuterStride<>(T * H)) = h;
  }
  MapM<S>(a.h_n, B, H) = CMapM<S>(a.h_tm + (T - 1) * B * H, B, H);
  MapM<S>(a.c_n, B, H) = CMapM<S>(a.cells + (T - 1) * B * H, B, H);
}

template <typename S>
void Backward(const LstmShape& s, const LstmBackwardArgs<S>& a) {
  const Eigen::Index B = s.batch, T = s.steps, D = s.input, H = s.hidden, G = 4 * H;
  const CMapM<S> w_hh(a.w_hh, G, H);
  Mat<S> dh = a.grad_h_n ? Mat<S>(CMapM<S>(a.grad_h_n, B, H)) : Mat<S>::Zero(B, H);
  Mat<S> dc = a.grad_c_n ? Mat<S>(CMapM<S>(a.grad_c_n, B, H)) : Mat<S>::Zero(B, H);
  for (Eigen::Index t = T - 1; t >= 0; --t) {
    if (a.grad_out) dh += CStepM<S>(a.grad_out + t * H, B, H, Eigen::OuterStride<>(T * H));
    const auto ga = CMapM<S>(a.gates + t * B * G, B, G).array();
    const auto i = ga.leftCols(H), f = ga.middleCols(H, H), g = ga.middleCols(2 * H, H), o = ga.rightCols(H);
    const auto tc = CMapM<S>(a.tanh_cells + t * B * H, B, H).array();
    const auto c_prev = CMapM<S>(t == 0 ? a.c0 : a.cells + (t - 1) * B * H, B, H).array();
    auto dca = dc.array();
    const auto dha = dh.array();
    dca += dha * o * (S(1) - tc.square());
    MapM<S> dg(a.grad_gates + t * B * G, B, G);
    auto dga = dg.array();
    dga.leftCols(H) = dca * g * i * (S(1) - i);
    dga.middleCols(H, H) = dca * c_prev * f * (S(1) - f);
    dga.middleCols(2 * H, H) = dca * i * (S(1) - g.square());
    dga.rightCols(H) = dha * tc * o * (S(1) - o);
    dca *= f;
    dh.noalias() = dg * w_hh;
  }
  MapM<S>(a.grad_h0, B, H) = dh;
  MapM<S>(a.grad_c0, B, H) = dc;
  const CMapM<S> dgates(a.grad_gates, T * B, G);
  MapM<S> dw_hh(a.grad_w_hh, G, H);
  dw_hh.noalias() = dgates.topRows(B).transpose() * CMapM<S>(a.h0, B, H);
  if (T > 1) dw_hh.noalias() += dgates.bottomRows((T - 1) * B).transpose() * CMapM<S>(a.h_tm, (T - 1) * B, H);
  MapM<S>(a.grad_w_ih, G, D).noalias() = dgates.transpose() * CMapM<S>(a.x_tm, T * B, D);
  Eigen::Map<Eigen::Matrix<S, 1, Eigen::Dynamic>>(a.grad_bias, G) = dgates.colwise().sum();
  const Mat<S> dx_tm = dgates * CMapM<S>(a.w_ih, G, D);
  for (Eigen::Index t = 0; t < T; ++t)
    StepM<S>(a.grad_x + t * D, B, D, Eigen::OuterStride<>(T * D)) = dx_tm.middleRows(t * B, B);
}

template <typename S>
void DenseForward(const DenseShape& s, const DenseArgs<S>& a) {
  const Eigen::Index B = s.batch, Ia = s.in_a, Ib = s.in_b, O = s.out;
  const CMapM<S> w(a.w, O, Ia + Ib);
  MapM<S> y(a.y, B, O);
  y.noalias() = CMapM<S>(a.a, B, Ia) * w.leftCols(Ia).transpose();
  if (Ib > 0) y.noalias() += CMapM<S>(a.b, B, Ib) * w.rightCols(Ib).transpose();
  y.rowwise() += Eigen::Map<const Eigen::Matrix<S, 1, Eigen::Dynamic>>(a.bias, O);
}

template <typename S>
void DenseBackward(const DenseShape& s, const DenseArgs<S>& a) {
  const Eigen::Index B = s.batch, Ia = s.in_a, Ib = s.in_b, O = s.out;
  const CMapM<S> w(a.w, O, Ia + Ib), dy(a.grad_y, B, O);
  MapM<S> dw(a.grad_w, O, Ia + Ib);
  dw.leftCols(Ia).noalias() = dy.transpose() * CMapM<S>(a.a, B, Ia);
  if (Ib > 0) dw.rightCols(Ib).noalias() = dy.transpose() * CMapM<S>(a.b, B, Ib);
  Eigen::Map<Eigen::Matrix<S, 1, Eigen::Dynamic>>(a.grad_bias, O) = dy.colwise().sum();
  if (a.grad_a) MapM<S>(a.grad_a, B, Ia).noalias() = dy * w.leftCols(Ia);
  if (a.grad_b && Ib > 0) MapM<S>(a.grad_b, B, Ib).noalias() = dy * w.rightCols(Ib);
}

template void Forward<float>(const LstmShape&, const LstmForwardArgs<float>&);
template void Forward<double>(const LstmShape&, const LstmForwardArgs<double>&);
template void Backward<float>(const LstmShape&, const LstmBackwardArgs<float>&);
template void Backward<double>(const LstmShape&, const LstmBackwardArgs<double>&);
template void DenseForward<float>(const DenseShape&, const DenseArgs<float>&);
template void DenseForward<double>(const DenseShape&, const DenseArgs<double>&);
template void DenseBackward<float>(const DenseShape&, const DenseArgs<float>&);
template void DenseBackward<double>(const DenseShape&, const DenseArgs<double>&);

}  // namespace handpose::prediction::internal::HANDPOSE_LSTM_ISA_NAMESPACE
