// AVX-512 build of the LSTM and dense kernels (compiled with -mavx512f/vl/dq/bw -mfma, called
// only after the run-time CPU check in lstm_kernel.cpp); Eigen's namespace renamed as in
// lstm_kernel_avx2.cpp.
#define Eigen handpose_eigen_avx512
#define HANDPOSE_LSTM_ISA_NAMESPACE avx512
#include "lstm_kernel_impl.hpp"
