// Quadratic-encoding fit at the thesis's size (7,093 synthetic postures ~ the thesis's 7,083,
// 136 features, 48 DOFs) side by side in one run: handpose's block-reduced fit, handpose's
// whole-design QR + SVD (block_reduction = false, the previous method), numpy.linalg.lstsq and
// scikit-learn's LinearRegression (bench/fit_peer.py on Debian's /usr/bin/python3, BLAS
// threads 1, given the design matrix ready-made; handpose's times include building it).
// Also: the accuracy of the block-reduced solution against the whole-design one and numpy's,
// and the per-pose quadratic evaluation time with the fitted coefficients.
//   bench_fit [--rounds 3] [--reps 5]
#include <algorithm>
#include <ctime>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include <unistd.h>

#include "handpose/core/error.hpp"
#include "handpose/core/threads.hpp"
#include "handpose/core/units.hpp"
#include "handpose/estimation/polynomial_encoder.hpp"
#include "synthetic_session.hpp"

namespace {
namespace fs = std::filesystem;
using namespace handpose::estimation;
// Process CPU time on both sides (time.process_time in the peer): the machine is shared, and
// CPU time is what a busy neighbour inflates least; every method runs on one thread.
double CpuSeconds() { return handpose::ProcessCpuSeconds(); }

double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const auto n = v.size();
  return n == 0 ? 0.0 : (n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]));
}

void WriteRaw(const fs::path& path, const Eigen::MatrixXd& m) {
  std::ofstream out(path, std::ios::binary);
  out.write(reinterpret_cast<const char*>(m.data()), static_cast<std::streamsize>(m.size() * sizeof(double)));
  if (!out) throw handpose::IoError(path.string() + ": cannot write");
}

Eigen::MatrixXd ReadRaw(const fs::path& path, Eigen::Index rows, Eigen::Index cols) {
  Eigen::MatrixXd m(rows, cols);
  std::ifstream in(path, std::ios::binary);
  in.read(reinterpret_cast<char*>(m.data()), static_cast<std::streamsize>(m.size() * sizeof(double)));
  if (!in) throw handpose::IoError(path.string() + ": cannot read the peer's solution");
  return m;
}

}  // namespace

int main(int argc, char** argv) {
  int rounds = 3, reps = 5;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string k = argv[i];
    if (k == "--rounds") rounds = std::max(1, std::atoi(argv[i + 1]));
    else if (k == "--reps") reps = std::max(1, std::atoi(argv[i + 1]));
    else {
      std::fprintf(stderr, "usage: bench_fit [--rounds N] [--reps N]\n");
      return 2;
    }
  }
  try {
    const auto model = test::LoadHand(HANDPOSE_BENCH_SOURCE_DIR);
    test::SyntheticOptions so;
    so.trials = 41;
    so.frames_per_trial = 173;
    const TrainingSet train = test::MakeSyntheticSession(model, so);
    Eigen::MatrixXd inputs, targets;
    BuildEncoderProblem(train, -1.0, &inputs, &targets);
    const auto& wraps = train.layout.wraps;
    const fs::path work = fs::temp_directory_path() / ("handpose_bench_fit_" + std::to_string(::getpid()));
    fs::create_directories(work);
    // The peer solves the problem Fit solves: wrapping DOFs (the root roll is near 180 deg)
    // unwrapped around their circular mean, as Fit does before its least squares.
    Eigen::MatrixXd unwrapped = targets;
    for (Eigen::Index d = 0; d < unwrapped.cols(); ++d) {
      if (!wraps[static_cast<std::size_t>(d)]) continue;
      const double center = CircularMean(unwrapped.col(d));
      for (Eigen::Index i = 0; i < unwrapped.rows(); ++i) unwrapped(i, d) = UnwrapAround(unwrapped(i, d), center);
    }
    WriteRaw(work / "design.f64", DesignMatrix(Encoding::kQuadratic, inputs));
    WriteRaw(work / "targets.f64", unwrapped);
    const fs::path peer = fs::path(HANDPOSE_BENCH_SOURCE_DIR) / "bench" / "fit_peer.py";
    std::map<std::string, std::vector<double>> times;
    EncoderFitOptions blocks, whole;
    whole.block_reduction = false;
    PolynomialEncoder fit_blocks, fit_whole;
    for (int r = 0; r < rounds; ++r) {
      for (int k = 0; k < reps; ++k) {
        double t0 = CpuSeconds();
        fit_blocks = PolynomialEncoder::Fit(inputs, targets, wraps, blocks);
        times["blocks"].push_back(CpuSeconds() - t0);
        t0 = CpuSeconds();
        fit_whole = PolynomialEncoder::Fit(inputs, targets, wraps, whole);
        times["whole"].push_back(CpuSeconds() - t0);
      }
      const std::string cmd = "OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 MKL_NUM_THREADS=1 /usr/bin/python3 " +
                              peer.string() + " " + work.string() + " " + std::to_string(inputs.rows()) + " 136 " +
                              std::to_string(targets.cols()) + " " + std::to_string(reps);
      FILE* p = popen(cmd.c_str(), "r");
      if (p == nullptr) throw handpose::Error("cannot run " + cmd);
      char line[65536];
      while (std::fgets(line, sizeof line, p) != nullptr) {
        std::istringstream in(line);
        std::string name;
        in >> name;
        for (double t; in >> t;) times[name].push_back(t);
      }
      if (pclose(p) != 0) throw handpose::Error("peer failed (python3-numpy, python3-sklearn?): " + cmd);
    }
    const Eigen::MatrixXd x_numpy = ReadRaw(work / "x_numpy.f64", 136, targets.cols());
    fs::remove_all(work);
    const Eigen::MatrixXd xb = fit_blocks.coefficients().transpose(), xw = fit_whole.coefficients().transpose();

    // Per-pose evaluation with the fitted coefficients (the estimators' hot path).
    Eigen::VectorXd u = inputs.row(0).transpose(), q(targets.cols());
    std::vector<double> eval_ns;
    constexpr int kCalls = 200000;
    for (int r = 0; r < 7; ++r) {
      const double t0 = CpuSeconds();
      double sink = 0;
      for (int i = 0; i < kCalls; ++i) {
        fit_blocks.Evaluate(u, q);
        sink += q[0];
        u[0] += 1e-12;
      }
      eval_ns.push_back(1e9 * (CpuSeconds() - t0) / kCalls);
      if (sink == 42.0) std::printf(" ");
    }

    const double blocks_ms = 1e3 * Median(times["blocks"]), whole_ms = 1e3 * Median(times["whole"]);
    const double numpy_ms = 1e3 * Median(times["numpy_lstsq"]), sklearn_ms = 1e3 * Median(times["sklearn"]);
    std::printf("quadratic fit, %lld x 136 x %lld, median of %d rounds x %d reps, CPU time, 1 thread\n",
                static_cast<long long>(inputs.rows()), static_cast<long long>(targets.cols()), rounds, reps);
    std::printf("%-34s %10s %14s\n", "method", "ms", "sklearn / it");
    std::printf("%-34s %10.1f %13.2fx\n", "handpose block-reduced (default)", blocks_ms, sklearn_ms / blocks_ms);
    std::printf("%-34s %10.1f %13.2fx\n", "handpose whole-design QR + SVD", whole_ms, sklearn_ms / whole_ms);
    std::printf("%-34s %10.1f %13.2fx\n", "numpy.linalg.lstsq", numpy_ms, sklearn_ms / numpy_ms);
    std::printf("%-34s %10.1f %13.2fx\n", "sklearn LinearRegression", sklearn_ms, 1.0);
    std::printf("block-reduced vs whole-design: |dX|/|X| = %.2e; vs numpy: %.2e\n", (xb - xw).norm() / xw.norm(),
                (xb - x_numpy).norm() / x_numpy.norm());
    std::printf("per-pose quadratic evaluation (48 DOFs): %.0f ns (median of 7 x %d calls)\n", Median(eval_ns),
                kCalls);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bench_fit: %s\n", e.what());
    return 1;
  }
  return 0;
}
