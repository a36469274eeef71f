// Baseline build of the LSTM kernels and the run-time choice between the builds.
#include "lstm_kernel.hpp"

#define HANDPOSE_LSTM_ISA_NAMESPACE baseline
#include "lstm_kernel_impl.hpp"

namespace handpose::prediction::internal {

#if HANDPOSE_PREDICTION_AVX2_KERNEL
namespace avx512 {
template <typename S>
void Forward(const LstmShape&, const LstmForwardArgs<S>&);
template <typename S>
void Backward(const LstmShape&, const LstmBackwardArgs<S>&);
template <typename S>
void DenseForward(const DenseShape&, const DenseArgs<S>&);
template <typename S>
void DenseBackward(const DenseShape&, const DenseArgs<S>&);
}  // namespace avx512
namespace avx2 {
template <typename S>
void Forward(const LstmShape&, const LstmForwardArgs<S>&);
template <typename S>
void Backward(const LstmShape&, const LstmBackwardArgs<S>&);
template <typename S>
void DenseForward(const DenseShape&, const DenseArgs<S>&);
template <typename S>
void DenseBackward(const DenseShape&, const DenseArgs<S>&);
}  // namespace avx2
#endif

namespace {
bool UseAvx512() {
#if HANDPOSE_PREDICTION_AVX2_KERNEL
  static const bool available = [] {
    __builtin_cpu_init();
    return __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512vl") &&
           __builtin_cpu_supports("avx512dq") && __builtin_cpu_supports("avx512bw") && __builtin_cpu_supports("fma");
  }();
  return available;
#else
  return false;
#endif
}
bool UseAvx2() {
#if HANDPOSE_PREDICTION_AVX2_KERNEL
  static const bool available = [] {
    __builtin_cpu_init();
    return __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
  }();
  return available;
#else
  return false;
#endif
}
}  // namespace

template <typename Scalar>
void LstmForward(const LstmShape& s, const LstmForwardArgs<Scalar>& a) {
#if HANDPOSE_PREDICTION_AVX2_KERNEL
  if (UseAvx512()) return avx512::Forward<Scalar>(s, a);
  if (UseAvx2()) return avx2::Forward<Scalar>(s, a);
#endif
  baseline::Forward<Scalar>(s, a);
}

template <typename Scalar>
void LstmBackward(const LstmShape& s, const LstmBackwardArgs<Scalar>& a) {
#if HANDPOSE_PREDICTION_AVX2_KERNEL
  if (UseAvx512()) return avx512::Backward<Scalar>(s, a);
  if (UseAvx2()) return avx2::Backward<Scalar>(s, a);
#endif
  baseline::Backward<Scalar>(s, a);
}

template <typename Scalar>
void DenseForward(const DenseShape& s, const DenseArgs<Scalar>& a) {
#if HANDPOSE_PREDICTION_AVX2_KERNEL
  if (UseAvx512()) return avx512::DenseForward<Scalar>(s, a);
  if (UseAvx2()) return avx2::DenseForward<Scalar>(s, a);
#endif
  baseline::DenseForward<Scalar>(s, a);
}

template <typename Scalar>
void DenseBackward(const DenseShape& s, const DenseArgs<Scalar>& a) {
#if HANDPOSE_PREDICTION_AVX2_KERNEL
  if (UseAvx512()) return avx512::DenseBackward<Scalar>(s, a);
  if (UseAvx2()) return avx2::DenseBackward<Scalar>(s, a);
#endif
  baseline::DenseBackward<Scalar>(s, a);
}

const char* LstmKernelIsa() { return UseAvx512() ? "avx512" : UseAvx2() ? "avx2-fma" : "baseline"; }

template void LstmForward<float>(const LstmShape&, const LstmForwardArgs<float>&);
template void LstmForward<double>(const LstmShape&, const LstmForwardArgs<double>&);
template void LstmBackward<float>(const LstmShape&, const LstmBackwardArgs<float>&);
template void LstmBackward<double>(const LstmShape&, const LstmBackwardArgs<double>&);
template void DenseForward<float>(const DenseShape&, const DenseArgs<float>&);
template void DenseForward<double>(const DenseShape&, const DenseArgs<double>&);
template void DenseBackward<float>(const DenseShape&, const DenseArgs<float>&);
template void DenseBackward<double>(const DenseShape&, const DenseArgs<double>&);

}  // namespace handpose::prediction::internal
