// The quadratic evaluation kernels (portable and AVX2+FMA) against the Eigen reference
// (ExpandFeatures + matrix-vector product) and a long-double dot product.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "handpose/core/error.hpp"
#include "handpose/core/rng.hpp"
#include "handpose/estimation/encoding.hpp"
#include "handpose/estimation/polynomial_encoder.hpp"
#include "handpose/estimation/quadratic_kernel.hpp"

namespace handpose::estimation {
namespace {
namespace HANDPOSE_TEST_FILE_ID {

// Inputs as the encoder sees them: relative positions (in), lifted fingers at -1, 0/1 flags.
Eigen::VectorXd RandomInput(Rng& rng) {
  Eigen::VectorXd u(15);
  for (int f = 0; f < 5; ++f) {
    const bool down = rng.Bernoulli(0.6);
    u[2 * f] = down ? rng.Uniform(0, 4) : -1.0;
    u[2 * f + 1] = down ? rng.Uniform(-2, 2) : -1.0;
    u[10 + f] = down ? 1.0 : 0.0;
  }
  return u;
}

void ExpectKernelMatchesReference(QuadraticKernel kernel, int n_dof, std::uint64_t seed) {
  Rng rng(seed);
  Eigen::MatrixXd c(n_dof, 136);
  for (Eigen::Index i = 0; i < c.size(); ++i) c.data()[i] = rng.Normal(0, 1);
  Eigen::VectorXd phi(136), got(n_dof);
  for (int trial = 0; trial < 50; ++trial) {
    const Eigen::VectorXd u = RandomInput(rng);
    ExpandFeatures(Encoding::kQuadratic, u, phi);
    const Eigen::VectorXd eigen_ref = c * phi;
    got.setConstant(std::nan(""));
    EvaluateQuadratic(kernel, u.data(), c.data(), n_dof, got.data());
    for (int d = 0; d < n_dof; ++d) {
      long double exact = 0, scale = 0;
      for (int f = 0; f < 136; ++f) {
        exact += static_cast<long double>(c(d, f)) * phi[f];
        scale += std::abs(static_cast<long double>(c(d, f)) * phi[f]);
      }
      // Both are 136-term double sums in different orders: each is within ~136 eps of the
      // sum of |terms|; 1e-12 of that scale is a 1e-12 relative error in the usual sense.
      const double tol = 1e-12 * static_cast<double>(scale);
      ASSERT_NEAR(got[d], eigen_ref[d], tol) << QuadraticKernelName(kernel) << " dof " << d << " of " << n_dof;
      ASSERT_NEAR(got[d], static_cast<double>(exact), tol) << QuadraticKernelName(kernel) << " dof " << d;
    }
    EXPECT_LE((got - eigen_ref).cwiseAbs().maxCoeff(), 1e-12 * eigen_ref.cwiseAbs().maxCoeff());
  }
}

TEST(QuadraticKernel, PortableMatchesEigenReference) {
  for (int n_dof : {48, 1, 3, 4, 5, 16, 17, 50, 97})
    ExpectKernelMatchesReference(QuadraticKernel::kPortable, n_dof, 100 + n_dof);
}

TEST(QuadraticKernel, Avx2FmaMatchesEigenReference) {
#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
  // The library's own check, against the compiler's view of this CPU.
  EXPECT_EQ(Avx2FmaAvailable(), __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma"));
#endif
  if (!Avx2FmaAvailable()) {
    EXPECT_THROW(EvaluateQuadratic(QuadraticKernel::kAvx2Fma, nullptr, nullptr, 0, nullptr), Error);
    EXPECT_EQ(BestQuadraticKernel(), QuadraticKernel::kPortable);
    GTEST_SKIP() << "no AVX2+FMA on this CPU or in this build";
  }
  EXPECT_EQ(BestQuadraticKernel(), QuadraticKernel::kAvx2Fma);
  EXPECT_STREQ(QuadraticKernelName(QuadraticKernel::kAuto), "avx2_fma");
  for (int n_dof : {48, 1, 3, 4, 5, 16, 17, 50, 97})  // every block size and remainder path
    ExpectKernelMatchesReference(QuadraticKernel::kAvx2Fma, n_dof, 200 + n_dof);
}

TEST(QuadraticKernel, EncoderEvaluateUsesItAndWrapsAngles) {
  Rng rng(7);
  Eigen::MatrixXd c(48, 136);
  for (Eigen::Index i = 0; i < c.size(); ++i) c.data()[i] = rng.Normal(0, 1);
  std::vector<bool> wraps(48, false);
  wraps[3] = wraps[5] = true;
  const PolynomialEncoder encoder(Encoding::kQuadratic, c, wraps, Eigen::VectorXd::Zero(48));
  Eigen::MatrixXd inputs(20, 15);
  for (int i = 0; i < 20; ++i) inputs.row(i) = RandomInput(rng).transpose();
  const Eigen::MatrixXd batch = encoder.EvaluateBatch(inputs);  // Eigen design-matrix product
  Eigen::VectorXd one(48);
  for (int i = 0; i < 20; ++i) {
    encoder.Evaluate(inputs.row(i).transpose(), one);
    EXPECT_LE((one - batch.row(i).transpose()).cwiseAbs().maxCoeff(), 1e-12 * batch.row(i).cwiseAbs().maxCoeff() + 1e-12);
    EXPECT_LE(std::abs(one[3]), std::numbers::pi + 1e-12);
    EXPECT_LE(std::abs(one[5]), std::numbers::pi + 1e-12);
  }
}

}  // namespace HANDPOSE_TEST_FILE_ID
}  // namespace
}  // namespace handpose::estimation
