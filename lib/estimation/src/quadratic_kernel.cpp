#include "handpose/estimation/quadratic_kernel.hpp"

#include "handpose/core/error.hpp"
#include "quadratic_kernel_impl.hpp"

namespace handpose::estimation {
namespace detail {
namespace {

constexpr int kInputs = 15;
constexpr int kFeatures = 136;

void Expand(const double* u, double* phi) {
  int k = 0;
  phi[k++] = 1.0;
  for (int i = 0; i < kInputs; ++i) phi[k++] = u[i];
  for (int i = 0; i < kInputs; ++i)
    for (int j = i; j < kInputs; ++j) phi[k++] = u[i] * u[j];
}

}  // namespace

// Feature-major like the AVX2 kernel, four features per pass over the output so each
// output element is loaded and stored once per four multiply-adds; __restrict (out never
// overlaps the coefficients, see the header) lets the compiler vectorise with whatever
// the baseline target offers.
void EvaluateQuadraticPortable(const double* u, const double* c, int n_dof, double* out) {
  alignas(32) double phi[kFeatures];
  Expand(u, phi);
  double* __restrict o = out;
  const long ld = n_dof;
  {
    const double* __restrict c0 = c;
    for (int r = 0; r < n_dof; ++r) o[r] = c0[r];  // phi[0] = 1
  }
  int f = 1;
  for (; f + 4 <= kFeatures; f += 4) {
    const double p0 = phi[f], p1 = phi[f + 1], p2 = phi[f + 2], p3 = phi[f + 3];
    const double* __restrict c0 = c + f * ld;
    const double* __restrict c1 = c0 + ld;
    const double* __restrict c2 = c1 + ld;
    const double* __restrict c3 = c2 + ld;
    for (int r = 0; r < n_dof; ++r) o[r] += (c0[r] * p0 + c1[r] * p1) + (c2[r] * p2 + c3[r] * p3);
  }
  for (; f < kFeatures; ++f) {
    const double p = phi[f];
    const double* __restrict col = c + f * ld;
    for (int r = 0; r < n_dof; ++r) o[r] += col[r] * p;
  }
}

}  // namespace detail

bool Avx2FmaAvailable() {
#if HANDPOSE_ESTIMATION_AVX2_KERNEL
  static const bool available = [] {
    __builtin_cpu_init();
    return __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
  }();
  return available;
#else
  return false;
#endif
}

QuadraticKernel BestQuadraticKernel() {
  return Avx2FmaAvailable() ? QuadraticKernel::kAvx2Fma : QuadraticKernel::kPortable;
}

const char* QuadraticKernelName(QuadraticKernel kernel) {
  switch (kernel) {
    case QuadraticKernel::kAuto: return QuadraticKernelName(BestQuadraticKernel());
    case QuadraticKernel::kPortable: return "portable";
    case QuadraticKernel::kAvx2Fma: return "avx2_fma";
  }
  return "?";
}

void EvaluateQuadratic(QuadraticKernel kernel, const double* u, const double* c, int n_dof, double* out) {
  using Fn = void (*)(const double*, const double*, int, double*);
  static const Fn best = [] {
#if HANDPOSE_ESTIMATION_AVX2_KERNEL
    if (Avx2FmaAvailable()) return static_cast<Fn>(&detail::EvaluateQuadraticAvx2Fma);
#endif
    return static_cast<Fn>(&detail::EvaluateQuadraticPortable);
  }();
  switch (kernel) {
    case QuadraticKernel::kAuto: best(u, c, n_dof, out); return;
    case QuadraticKernel::kPortable: detail::EvaluateQuadraticPortable(u, c, n_dof, out); return;
    case QuadraticKernel::kAvx2Fma:
#if HANDPOSE_ESTIMATION_AVX2_KERNEL
      if (Avx2FmaAvailable()) {
        detail::EvaluateQuadraticAvx2Fma(u, c, n_dof, out);
        return;
      }
#endif
      throw Error("quadratic kernel: AVX2+FMA requested, but this build or CPU does not support it");
  }
}

}  // namespace handpose::estimation
