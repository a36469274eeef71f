// The AVX2+FMA kernel of the quadratic encoding. This file alone is compiled with -mavx2
// -mfma (lib/estimation/CMakeLists.txt). It includes no Eigen and no standard header with
// inline functions or templates: the linker keeps one copy of every inline function used
// by several translation units, and an AVX2 copy could then run on a CPU without AVX2
// (one-definition rule). Everything here has internal linkage except the entry point,
// which is only called after the run-time CPU check in quadratic_kernel.cpp.
#include "quadratic_kernel_impl.hpp"

#if HANDPOSE_ESTIMATION_AVX2_KERNEL
#include <immintrin.h>

namespace handpose::estimation::detail {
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

// out[r0, r0 + 4 kVectors) = C phi: one 4-wide FMA per coefficient, the accumulators stay
// in registers over all 136 features (12 vectors = 48 DOFs use 13 of the 16 ymm registers).
template <int kVectors>
void Block(const double* phi, const double* c, int ld, int r0, double* out) {
  __m256d acc[kVectors];
#pragma GCC unroll 16
  for (int v = 0; v < kVectors; ++v) acc[v] = _mm256_loadu_pd(c + r0 + 4 * v);  // phi[0] = 1
  for (int f = 1; f < kFeatures; ++f) {
    const __m256d p = _mm256_broadcast_sd(phi + f);
    const double* col = c + static_cast<long>(f) * ld + r0;
#pragma GCC unroll 16
    for (int v = 0; v < kVectors; ++v) acc[v] = _mm256_fmadd_pd(_mm256_loadu_pd(col + 4 * v), p, acc[v]);
  }
#pragma GCC unroll 16
  for (int v = 0; v < kVectors; ++v) _mm256_storeu_pd(out + r0 + 4 * v, acc[v]);
}

}  // namespace

void EvaluateQuadraticAvx2Fma(const double* u, const double* c, int n_dof, double* out) {
  alignas(32) double phi[kFeatures];
  Expand(u, phi);
  int r = 0;
  for (; r + 48 <= n_dof; r += 48) Block<12>(phi, c, n_dof, r, out);
  for (; r + 16 <= n_dof; r += 16) Block<4>(phi, c, n_dof, r, out);
  for (; r + 4 <= n_dof; r += 4) Block<1>(phi, c, n_dof, r, out);
  for (; r < n_dof; ++r) {
    double sum = c[r];
    for (int f = 1; f < kFeatures; ++f) sum += c[static_cast<long>(f) * n_dof + r] * phi[f];
    out[r] = sum;
  }
}

}  // namespace handpose::estimation::detail
#endif  // HANDPOSE_ESTIMATION_AVX2_KERNEL
