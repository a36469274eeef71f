// The per-pose hot path of the quadratic encoding: q = C phi(u) for u in R^15 (136
// features, docs/estimation.md order), on raw column-major coefficients (n_dof x 136,
// leading dimension n_dof). Two implementations, chosen at run time: a portable one and
// an AVX2+FMA one for CPUs that have both (PolynomialEncoder::Evaluate uses the best).
#pragma once

namespace handpose::estimation {

enum class QuadraticKernel { kAuto, kPortable, kAvx2Fma };

// True when this build contains the AVX2+FMA kernel and the CPU supports both extensions.
bool Avx2FmaAvailable();
// The kernel kAuto resolves to: kAvx2Fma when available, else kPortable.
QuadraticKernel BestQuadraticKernel();
const char* QuadraticKernelName(QuadraticKernel kernel);  // "portable", "avx2_fma"

// u: 15 values; coefficients: n_dof x 136, column-major, leading dimension n_dof; out:
// n_dof values (must not overlap the inputs). Throws Error for kAvx2Fma where unavailable.
void EvaluateQuadratic(QuadraticKernel kernel, const double* u, const double* coefficients, int n_dof, double* out);

}  // namespace handpose::estimation
