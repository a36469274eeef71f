// Streaming-estimation and streaming-prediction latency of lib/runtime on one core. Goal: p99 < 100 us per frame
// with 2-5 contacts, labelling events included (a new contact id every `relabel_every`
// frames). The model is a quadratic/cubic encoding trained by lib/estimation on a synthetic
// session of 7,200 frames (the size of the thesis's training set), exported full or
// PCA-reduced. Google Benchmark reports the mean; the p50/p99/max over single frames (thread
// CPU time, so that preemption on a shared machine does not count) and the runtime file
// size are reported as counters.
// Prediction (goal p99 < 200 us per frame): gaze (3 channels) and vr-combined (27) networks
// at the default sizes of configs/train (LSTM 64, dense 64 -> 32 -> 6 classes, L = 50) with
// random weights (latency and file size depend only on the shapes), windowed (50 LSTM steps
// per frame, the trained model) and streaming (one step).
#include <random>
#include <algorithm>
#include <ctime>

#include <benchmark/benchmark.h>

#include "estimation/synthetic_session.hpp"
#include "handpose/export/estimation_export.hpp"
#include "handpose/runtime/streaming_estimator.hpp"
#include "handpose/runtime/streaming_predictor.hpp"

namespace {

using namespace handpose;

struct Setup {
  estimation::TrainingSet test;
  std::map<std::string, runtime::EstimationModelData> models;
};

const Setup& GetSetup() {
  static const Setup setup = [] {
    Setup s;
    const auto hand = estimation::test::LoadHand(HANDPOSE_SOURCE_DIR);
    estimation::test::SyntheticOptions o;
    o.trials = 120;
    o.frames_per_trial = 60;
    const auto train = estimation::test::MakeSyntheticSession(hand, o);
    o.seed = 5;
    o.trials = 20;
    s.test = estimation::test::MakeSyntheticSession(hand, o);
    for (auto enc : {estimation::Encoding::kQuadratic, estimation::Encoding::kCubic}) {
      estimation::EncoderFitOptions fit;
      fit.encoding = enc;
      const auto model = estimation::TrainEncodingModel(train, fit);
      const std::string name(estimation::EncodingName(enc));
      s.models[name] = exporter::ToRuntimeEstimation(model, io::DeviceGeometry::IPad2(), {}, Provenance{});
      if (enc == estimation::Encoding::kQuadratic)
        s.models[name + "_pca12"] = exporter::ToRuntimeEstimation(model, io::DeviceGeometry::IPad2(), {12, 0.0}, Provenance{});
    }
    return s;
  }();
  return setup;
}

void Stream(benchmark::State& state, const std::string& model_name, int relabel_every) {
  const Setup& s = GetSetup();
  const auto& data = s.models.at(model_name);
  auto model = std::make_shared<const runtime::EstimationModel>(data);
  runtime::StreamingEstimator est(model);
  // Frames with 2..5 contacts; ids renewed every `relabel_every` frames.
  std::vector<std::vector<runtime::Contact>> frames;
  for (int i = 0; i < s.test.size(); ++i) {
    std::vector<runtime::Contact> f;
    for (int k = 0; k < 5; ++k)
      if (s.test.touches[i].down(k))
        f.push_back({(i / relabel_every) * 10 + k, s.test.touches[i].position_in(k, 0), s.test.touches[i].position_in(k, 1)});
    if (f.size() >= 2) frames.push_back(f);
  }
  std::vector<double> pose(static_cast<std::size_t>(model->num_dofs()));
  std::vector<double> times_us, relabel_us;
  std::size_t i = 0;
  runtime::FrameInfo info;
  for (auto _ : state) {
    const auto& f = frames[i++ % frames.size()];
    timespec t0{}, t1{};
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t0);
    est.Update(f.data(), static_cast<int>(f.size()), pose.data(), &info);
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t1);
    benchmark::DoNotOptimize(pose.data());
    const double us = static_cast<double>(t1.tv_sec - t0.tv_sec) * 1e6 + static_cast<double>(t1.tv_nsec - t0.tv_nsec) * 1e-3;
    times_us.push_back(us);
    if (info.relabelled) relabel_us.push_back(us);
  }
  auto pct = [](std::vector<double> v, double q) {
    if (v.empty()) return 0.0;
    std::sort(v.begin(), v.end());
    return v[std::min(v.size() - 1, static_cast<std::size_t>(q * static_cast<double>(v.size())))];
  };
  state.counters["p50_us"] = pct(times_us, 0.50);
  state.counters["p99_us"] = pct(times_us, 0.99);
  state.counters["max_us"] = pct(times_us, 1.0);
  state.counters["relabel_frac"] = static_cast<double>(relabel_us.size()) / std::max<std::size_t>(1, times_us.size());
  state.counters["relabel_p50_us"] = pct(relabel_us, 0.50);
  state.counters["relabel_p99_us"] = pct(relabel_us, 0.99);
  state.counters["file_kB"] = static_cast<double>(runtime::Serialize(data.ToFile()).size()) / 1000.0;
  state.counters["db_poses"] = static_cast<double>(data.database.cols());
}

void BM_StreamQuadratic(benchmark::State& s) { Stream(s, "quadratic", static_cast<int>(s.range(0))); }
void BM_StreamQuadraticPca12(benchmark::State& s) { Stream(s, "quadratic_pca12", static_cast<int>(s.range(0))); }
void BM_StreamCubic(benchmark::State& s) { Stream(s, "cubic", static_cast<int>(s.range(0))); }
// 1: a labelling event every frame (worst case); 30: one per second at 30 Hz touch input.
BENCHMARK(BM_StreamQuadratic)->Arg(1)->Arg(30)->Arg(1000000);
BENCHMARK(BM_StreamQuadraticPca12)->Arg(1)->Arg(30);
BENCHMARK(BM_StreamCubic)->Arg(1)->Arg(30);

runtime::GraspModelData DefaultSizeGraspModel(int channels, bool gaze) {
  std::mt19937_64 rng(17);
  std::normal_distribution<float> normal(0.0f, 1.0f);
  auto random = [&](Eigen::Index r, Eigen::Index c, float scale) {
    runtime::MatrixRf m(r, c);
    for (Eigen::Index i = 0; i < m.size(); ++i) m.data()[i] = scale * normal(rng);
    return m;
  };
  constexpr int kHidden = 64, kClasses = 6;
  runtime::GraspModelData m;
  m.network = gaze ? "gaze" : "vr-combined";
  m.class_names = {"idle", "grasp1", "grasp2", "grasp3", "grasp4", "grasp5"};
  for (int c = 0; c < channels; ++c) m.channel_names.push_back("ch" + std::to_string(c));
  m.mean = Eigen::VectorXf::Zero(channels);
  m.stddev = Eigen::VectorXf::Ones(channels);
  m.valid_channel = gaze ? 2 : -1;
  m.sequence_length = 50;
  m.lstm.push_back({random(4 * kHidden, channels, 0.3f), random(4 * kHidden, kHidden, 0.15f),
                    random(4 * kHidden, 1, 0.1f), random(4 * kHidden, 1, 0.1f)});
  int in = kHidden;
  for (int out : {64, 32, kClasses}) {
    m.dense.push_back({random(out, in, 0.2f), random(out, 1, 0.1f)});
    in = out;
  }
  m.provenance = {"tool=bench"};
  return m;
}

void Predict(benchmark::State& state, int channels, bool gaze, runtime::PredictionMode mode) {
  const runtime::GraspModelData data = DefaultSizeGraspModel(channels, gaze);
  runtime::StreamingPredictor p(std::make_shared<const runtime::GraspModel>(data), mode);
  std::mt19937_64 rng(3);
  std::normal_distribution<float> normal(0.0f, 1.0f);
  std::vector<std::vector<float>> samples(1000, std::vector<float>(static_cast<std::size_t>(channels)));
  for (auto& s : samples) {
    for (auto& v : s) v = normal(rng);
    if (gaze) s[2] = 1.0f;
  }
  std::vector<float> like(6);
  std::vector<double> times_us;
  std::size_t i = 0;
  for (auto _ : state) {
    const auto& s = samples[i++ % samples.size()];
    timespec t0{}, t1{};
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t0);
    p.Update(s.data(), channels, like.data());
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t1);
    benchmark::DoNotOptimize(like.data());
    times_us.push_back(static_cast<double>(t1.tv_sec - t0.tv_sec) * 1e6 + static_cast<double>(t1.tv_nsec - t0.tv_nsec) * 1e-3);
  }
  auto pct = [](std::vector<double> v, double q) {
    if (v.empty()) return 0.0;
    std::sort(v.begin(), v.end());
    return v[std::min(v.size() - 1, static_cast<std::size_t>(q * static_cast<double>(v.size())))];
  };
  // The first L frames of a trial run shorter windows; the percentiles include them (one trial here).
  state.counters["p50_us"] = pct(times_us, 0.50);
  state.counters["p99_us"] = pct(times_us, 0.99);
  state.counters["max_us"] = pct(times_us, 1.0);
  state.counters["file_kB"] = static_cast<double>(runtime::Serialize(data.ToFile()).size()) / 1000.0;
}

void BM_PredictGazeWindowed(benchmark::State& s) { Predict(s, 3, true, runtime::PredictionMode::kWindowed); }
void BM_PredictGazeStreaming(benchmark::State& s) { Predict(s, 3, true, runtime::PredictionMode::kStreaming); }
void BM_PredictVrCombinedWindowed(benchmark::State& s) { Predict(s, 27, false, runtime::PredictionMode::kWindowed); }
void BM_PredictVrCombinedStreaming(benchmark::State& s) { Predict(s, 27, false, runtime::PredictionMode::kStreaming); }
BENCHMARK(BM_PredictGazeWindowed);
BENCHMARK(BM_PredictGazeStreaming);
BENCHMARK(BM_PredictVrCombinedWindowed);
BENCHMARK(BM_PredictVrCombinedStreaming);

}  // namespace

BENCHMARK_MAIN();
