// Speed of the chapter-4 methods at the thesis's sizes: 7,083 training postures, 48 DOFs,
// 136 quadratic features. Goals (docs/estimation.md): quadratic evaluation <= 0.3 us,
// five-contact labelling < 1 ms, quadratic fit < 0.2 s, PCB IK (100 iterations) < 1 ms.
#include <benchmark/benchmark.h>

#include "handpose/core/rng.hpp"
#include "handpose/estimation/encoding_estimator.hpp"
#include "handpose/estimation/model_file.hpp"
#include "handpose/estimation/nn_estimator.hpp"
#include "handpose/estimation/quadratic_kernel.hpp"
#include "handpose/estimation/synergy_ik.hpp"
#include "synthetic_session.hpp"

namespace {

using namespace handpose::estimation;

struct Fixture {
  handpose::kinematics::HandModel model = test::LoadHand(HANDPOSE_BENCH_SOURCE_DIR);
  TrainingSet train, test_set;
  Eigen::MatrixXd inputs, targets;
  Fixture() {
    test::SyntheticOptions o;
    o.trials = 41;
    o.frames_per_trial = 173;  // 7,093 postures, the thesis's 7,083 rounded up to whole trials
    train = test::MakeSyntheticSession(model, o);
    o.trials = 10;
    o.frames_per_trial = 50;
    o.seed = 5;
    test_set = test::MakeSyntheticSession(model, o);
    BuildEncoderProblem(train, -1.0, &inputs, &targets);
  }
  std::vector<int> FramesWith(int contacts) const {
    std::vector<int> rows;
    for (int i = 0; i < test_set.size(); ++i)
      if (test_set.touches[i].num_down() == contacts) rows.push_back(i);
    return rows;
  }
};

Fixture& Data() {
  static Fixture f;
  return f;
}

void BM_Evaluate(benchmark::State& state) {
  const auto encoding = static_cast<Encoding>(state.range(0));
  handpose::Rng rng(1);
  Eigen::MatrixXd c(48, NumFeatures(encoding));
  for (Eigen::Index i = 0; i < c.size(); ++i) c.data()[i] = rng.Normal();
  std::vector<bool> wraps(48, false);
  wraps[3] = wraps[5] = true;
  const PolynomialEncoder encoder(encoding, c, wraps, Eigen::VectorXd::Zero(48));
  Eigen::VectorXd u(15), q(48);
  for (int i = 0; i < 15; ++i) u[i] = rng.Uniform(-1, 3);
  for (auto _ : state) {
    encoder.Evaluate(u, q);
    benchmark::DoNotOptimize(q.data());
    u[0] += 1e-9;
  }
  state.SetLabel(std::string(EncodingName(encoding)) + " 48 x " + std::to_string(NumFeatures(encoding)));
}
BENCHMARK(BM_Evaluate)->Arg(0)->Arg(1)->Arg(2);

// The quadratic kernels one by one (0 portable, 1 AVX2+FMA), and the Eigen path that
// Evaluate used before the kernels (ExpandFeatures + matrix-vector product).
void BM_EvaluateQuadraticKernel(benchmark::State& state) {
  const int which = static_cast<int>(state.range(0));
  const auto kernel = which == 1 ? QuadraticKernel::kAvx2Fma : QuadraticKernel::kPortable;
  if (which == 1 && !Avx2FmaAvailable()) {
    state.SkipWithError("no AVX2+FMA");
    return;
  }
  handpose::Rng rng(1);
  Eigen::MatrixXd c(48, 136);
  for (Eigen::Index i = 0; i < c.size(); ++i) c.data()[i] = rng.Normal();
  Eigen::VectorXd u(15), q(48), phi(136);
  for (int i = 0; i < 15; ++i) u[i] = rng.Uniform(-1, 3);
  for (auto _ : state) {
    if (which == 2) {
      ExpandFeatures(Encoding::kQuadratic, u, phi);
      q.noalias() = c * phi;
    } else {
      EvaluateQuadratic(kernel, u.data(), c.data(), 48, q.data());
    }
    benchmark::DoNotOptimize(q.data());
    u[0] += 1e-9;
  }
  state.SetLabel(which == 2 ? "eigen (before)" : QuadraticKernelName(kernel));
}
BENCHMARK(BM_EvaluateQuadraticKernel)->Arg(0)->Arg(1)->Arg(2);

void BM_FitQuadratic(benchmark::State& state) {
  auto& d = Data();
  for (auto _ : state) {
    auto encoder = PolynomialEncoder::Fit(d.inputs, d.targets, d.train.layout.wraps, {});
    benchmark::DoNotOptimize(encoder.coefficients().data());
  }
  state.SetLabel(std::to_string(d.inputs.rows()) + " x 136 x 48");
}
BENCHMARK(BM_FitQuadratic)->Unit(benchmark::kMillisecond)->MinTime(2.0);

void BM_LabelQuadratic(benchmark::State& state) {
  auto& d = Data();
  const int contacts = static_cast<int>(state.range(0));
  PoseSpaceOptions space;
  space.method = state.range(1) ? NnMethod::kBruteForce : NnMethod::kKdTree;
  EncoderFitOptions fit;
  const EstimationModel m = TrainEncodingModel(d.train, fit, -1.0, space);
  EncodingEstimator est = m.MakeEstimator();
  const auto rows = d.FramesWith(contacts);
  Eigen::VectorXd pose(48);
  std::size_t i = 0;
  for (auto _ : state) {
    const int row = rows[i++ % rows.size()];
    const auto r = est.EstimateUnlabelled(ContactsOf(d.test_set.touches[row], d.test_set.contact_ids[row]), pose);
    benchmark::DoNotOptimize(r.score);
  }
  state.SetLabel(std::to_string(contacts) + " contacts, " + (state.range(1) ? "brute force" : "kd-tree"));
}
BENCHMARK(BM_LabelQuadratic)->Args({5, 0})->Args({5, 1})->Args({3, 0})->Args({2, 0})->Unit(benchmark::kMicrosecond);

void BM_NnBaseline(benchmark::State& state) {
  auto& d = Data();
  NearestNeighbourEstimator nn(d.train);
  const auto rows = d.FramesWith(5);
  Eigen::VectorXd pose(48);
  std::size_t i = 0;
  for (auto _ : state) {
    const int row = rows[i++ % rows.size()];
    if (state.range(0)) nn.EstimateUnlabelled(ContactsOf(d.test_set.touches[row], d.test_set.contact_ids[row]), pose);
    else nn.EstimateLabelled(d.test_set.touches[row], pose);
    benchmark::DoNotOptimize(pose.data());
  }
  state.SetLabel(state.range(0) ? "5 contacts, labelling" : "labels given");
}
BENCHMARK(BM_NnBaseline)->Arg(0)->Arg(1)->Unit(benchmark::kMicrosecond);

void BM_PcbIk(benchmark::State& state) {
  auto& d = Data();
  static const Synergies synergies = Synergies::Fit(d.train, d.model);
  PcbIkEstimator pcb(d.model, synergies, d.train);
  const auto rows = d.FramesWith(static_cast<int>(state.range(0)));
  Eigen::VectorXd pose(48);
  std::size_t i = 0;
  for (auto _ : state) {
    pcb.EstimateLabelled(d.test_set.touches[rows[i++ % rows.size()]], pose);
    benchmark::DoNotOptimize(pose.data());
  }
  state.SetLabel(std::to_string(state.range(0)) + " contacts, 100 iterations");
}
BENCHMARK(BM_PcbIk)->Arg(5)->Arg(2)->Unit(benchmark::kMicrosecond);

void BM_CeresIk(benchmark::State& state) {
  auto& d = Data();
  static const Synergies synergies = Synergies::Fit(d.train, d.model);
  CeresIkEstimator ik(d.model, synergies, d.train);
  const auto rows = d.FramesWith(static_cast<int>(state.range(0)));
  Eigen::VectorXd pose(48);
  std::size_t i = 0;
  for (auto _ : state) {
    ik.EstimateLabelled(d.test_set.touches[rows[i++ % rows.size()]], pose);
    benchmark::DoNotOptimize(pose.data());
  }
  state.SetLabel(std::to_string(state.range(0)) + " contacts");
}
BENCHMARK(BM_CeresIk)->Arg(5)->Arg(2)->Unit(benchmark::kMicrosecond);

}  // namespace

BENCHMARK_MAIN();
