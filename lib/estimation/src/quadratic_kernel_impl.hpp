// Private: the two implementations behind EvaluateQuadratic (quadratic_kernel.hpp).
// Declarations only — quadratic_kernel_avx2.cpp is compiled with -mavx2 -mfma and must
// not share any inline function or template with other translation units.
#pragma once

namespace handpose::estimation::detail {

void EvaluateQuadraticPortable(const double* u, const double* coefficients, int n_dof, double* out);
void EvaluateQuadraticAvx2Fma(const double* u, const double* coefficients, int n_dof, double* out);

}  // namespace handpose::estimation::detail
