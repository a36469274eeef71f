// Streaming-estimation and streaming-prediction latency of lib/runtime on one core.
// Estimation (goal p99 < 100 us per frame, 2-5 contacts, labelling events included): a
// simulated estimation experiment (lib/synth, scale 0.25) is synchronised by lib/sync; the
// quadratic / cubic encoding is trained on its training session and exported full or
// PCA-reduced; the test session's touch frames with 2-5 contacts are replayed in order with
// the device's contact ids, so labelling runs exactly where a new contact appears in the data
// ("replay"). "every_frame" forces a relabel in every frame (the worst case: every contact new).
// Google Benchmark reports the mean; p50/p99/max over single frames (thread CPU time, so that
// preemption on a shared machine does not count), the relabel share, the relabel frames'
// own p50/p99 and the runtime file size are counters.
// Prediction (goal p99 < 200 us per frame): gaze (3 channels) and vr-combined (27) networks
// at the default sizes of configs/train (LSTM 64, dense 64 -> 32 -> 6 classes, L = 50) with
// random weights (latency and file size depend only on the shapes), windowed (50 LSTM steps
// per frame, the trained model) and streaming (one step).
#include <unistd.h>

#include <algorithm>
#include <ctime>
#include <filesystem>
#include <map>
#include <random>

#include <benchmark/benchmark.h>

#include "handpose/estimation/model_file.hpp"
#include "handpose/estimation/session_file.hpp"
#include "handpose/export/estimation_export.hpp"
#include "handpose/runtime/streaming_estimator.hpp"
#include "handpose/runtime/streaming_predictor.hpp"
#include "handpose/sync/session_sync.hpp"
#include "handpose/synth/estimation.hpp"

namespace {

using namespace handpose;

struct Setup {
  std::vector<std::vector<runtime::Contact>> replay;  // the test session's frames, 2-5 contacts
  std::map<std::string, runtime::EstimationModelData> models;
};

const Setup& GetSetup() {
  static const Setup setup = [] {
    Setup s;
    const auto dir = std::filesystem::temp_directory_path() / ("handpose_bench_runtime_" + std::to_string(getpid()));
    synth::EstimationOptions o;
    o.scale = 0.25;
    o.seed = 3;
    Provenance provenance;
    provenance.tool = "bench_runtime";
    synth::SimulateEstimation(o, dir, provenance);
    const auto sync = [&](const std::string& name) {
      const auto descriptor = sync::ReadSessionDescriptor(dir / name);
      return std::make_pair(descriptor, sync::SynchronizeSession(descriptor, sync::SyncOptions{}));
    };
    const auto [train_descriptor, train_sync] = sync("train");
    sync::WriteSyncedSession(dir / "train.h5", train_descriptor, train_sync, provenance);
    const estimation::TrainingSet train = estimation::ReadSession(dir / "train.h5");
    const sync::SyncResult test = sync("test").second;
    for (Eigen::Index r = 0; r < test.contact.rows(); ++r) {
      std::vector<runtime::Contact> f;
      for (int k = 0; k < 5; ++k)
        if (test.contact(r, k)) f.push_back({test.contact_id(r, k), test.touch_in(r, 2 * k), test.touch_in(r, 2 * k + 1)});
      if (f.size() >= 2) s.replay.push_back(f);
    }
    std::filesystem::remove_all(dir);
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

double Percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<std::size_t>(q * static_cast<double>(v.size())))];
}

// every_frame: contact ids renewed in every frame, so every frame relabels.
void Stream(benchmark::State& state, const std::string& model_name, bool every_frame) {
  const Setup& s = GetSetup();
  const auto& data = s.models.at(model_name);
  auto model = std::make_shared<const runtime::EstimationModel>(data);
  runtime::StreamingEstimator est(model);
  std::vector<std::vector<runtime::Contact>> frames = s.replay;
  if (every_frame)
    for (std::size_t i = 0; i < frames.size(); ++i)
      for (std::size_t c = 0; c < frames[i].size(); ++c) frames[i][c].id = static_cast<std::int64_t>(10 * i + c);
  std::vector<double> pose(static_cast<std::size_t>(model->num_dofs()));
  std::vector<double> times_us, relabel_us;
  times_us.reserve(1 << 20);
  relabel_us.reserve(1 << 20);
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
  state.counters["p50_us"] = Percentile(times_us, 0.50);
  state.counters["p99_us"] = Percentile(times_us, 0.99);
  state.counters["max_us"] = Percentile(times_us, 1.0);
  state.counters["relabel_frac"] = static_cast<double>(relabel_us.size()) / std::max<std::size_t>(1, times_us.size());
  state.counters["relabel_p50_us"] = Percentile(relabel_us, 0.50);
  state.counters["relabel_p99_us"] = Percentile(relabel_us, 0.99);
  state.counters["file_kB"] = static_cast<double>(runtime::Serialize(data.ToFile()).size()) / 1000.0;
  state.counters["db_poses"] = static_cast<double>(data.database.cols());
  state.counters["frames"] = static_cast<double>(frames.size());
}

void BM_StreamQuadratic(benchmark::State& s) { Stream(s, "quadratic", s.range(0) != 0); }
void BM_StreamQuadraticPca12(benchmark::State& s) { Stream(s, "quadratic_pca12", s.range(0) != 0); }
void BM_StreamCubic(benchmark::State& s) { Stream(s, "cubic", s.range(0) != 0); }
BENCHMARK(BM_StreamQuadratic)->ArgName("every_frame")->Arg(0)->Arg(1);
BENCHMARK(BM_StreamQuadraticPca12)->ArgName("every_frame")->Arg(0)->Arg(1);
BENCHMARK(BM_StreamCubic)->ArgName("every_frame")->Arg(0)->Arg(1);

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
  // The first L frames of a trial run shorter windows; the percentiles include them (one trial here).
  state.counters["p50_us"] = Percentile(times_us, 0.50);
  state.counters["p99_us"] = Percentile(times_us, 0.99);
  state.counters["max_us"] = Percentile(times_us, 1.0);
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
