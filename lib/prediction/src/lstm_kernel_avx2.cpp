// AVX2+FMA build of the LSTM kernels (compiled with -mavx2 -mfma, called only after the
// run-time CPU check in lstm_kernel.cpp). Eigen's namespace is renamed in this file so that
// its inline functions, compiled here for AVX2, can never be merged by the linker with the
// baseline copies the rest of the library uses (the identical-symbol ODR trap of per-file
// ISA flags).
#define Eigen handpose_eigen_avx2
#define HANDPOSE_LSTM_ISA_NAMESPACE avx2
#include "lstm_kernel_impl.hpp"
