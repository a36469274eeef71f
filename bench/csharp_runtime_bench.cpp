// Per-frame latency of the runtime from C# (bindings/csharp under Debian's Mono, P/Invoke
// into libhandpose_runtime.so) beside the C++ figures, in one run on the same frames and the
// same clock (thread CPU time, as bench_runtime). Streams as in bench_runtime: a simulated
// estimation experiment (lib/synth, --scale) synchronised by lib/sync, the quadratic encoding
// trained on its training session and exported; the test session's frames with 2-5 contacts
// replayed with the device's contact ids ("replay"), and with new ids in every frame
// ("relabel every frame"); grasp networks with random weights at the configs/train LSTM size
// (64 units, L = 50; a small dense head), gaze (3 channels) and VR combined (27), windowed and
// streaming. Columns: the C++ class (StreamingEstimator / StreamingPredictor), the C ABI
// called from C++ (what P/Invoke calls: a lock and the argument checks more), and C#.
//   bench_runtime_csharp [--frames N] [--warmup N] [--scale S]
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>

#include "handpose/estimation/session_file.hpp"
#include "handpose/export/estimation_export.hpp"
#include "handpose/runtime/streaming_estimator.hpp"
#include "handpose/runtime/streaming_predictor.hpp"
#include "handpose/sync/session_sync.hpp"
#include "handpose/synth/estimation.hpp"
#include "handpose_runtime.h"
#include "synthetic_grasp_model.hpp"

namespace {

using namespace handpose;
namespace fs = std::filesystem;

double NowUs() {
  timespec t{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) * 1e6 + static_cast<double>(t.tv_nsec) * 1e-3;
}

struct Stats {
  double p50 = 0, p99 = 0;
};

Stats Percentiles(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  auto q = [&](double p) { return v[std::min(v.size() - 1, static_cast<std::size_t>(p * static_cast<double>(v.size())))]; };
  return {q(0.50), q(0.99)};
}

template <typename T>
void Put(std::ofstream& out, T v) {
  out.write(reinterpret_cast<const char*>(&v), sizeof(T));
}

void WriteFrames(const fs::path& path, const std::vector<std::vector<runtime::Contact>>& frames) {
  std::ofstream out(path, std::ios::binary);
  for (const auto& f : frames) {
    Put<std::int32_t>(out, static_cast<std::int32_t>(f.size()));
    for (const auto& c : f) {
      Put<std::int64_t>(out, c.id);
      Put<double>(out, c.x);
      Put<double>(out, c.y);
    }
  }
}

}  // namespace

int main(int argc, char** argv) {
  int frames_n = 20000, warmup = 2000;
  double scale = 0.25;
  for (int a = 1; a + 1 < argc; a += 2) {
    const std::string k = argv[a];
    if (k == "--frames") frames_n = std::stoi(argv[a + 1]);
    else if (k == "--warmup") warmup = std::stoi(argv[a + 1]);
    else if (k == "--scale") scale = std::stod(argv[a + 1]);
    else {
      std::fprintf(stderr, "usage: bench_runtime_csharp [--frames N] [--warmup N] [--scale S]\n");
      return 2;
    }
  }
  const fs::path dir = fs::temp_directory_path() / ("handpose_bench_csharp_" + std::to_string(getpid()));
  fs::create_directories(dir);
  // --- the streams (as bench_runtime) ---
  synth::EstimationOptions o;
  o.scale = scale;
  o.seed = 3;
  Provenance provenance;
  provenance.tool = "bench_runtime_csharp";
  synth::SimulateEstimation(o, dir / "sim", provenance);
  const auto sync = [&](const std::string& name) {
    const auto descriptor = sync::ReadSessionDescriptor(dir / "sim" / name);
    return std::make_pair(descriptor, sync::SynchronizeSession(descriptor, sync::SyncOptions{}));
  };
  const auto [train_descriptor, train_sync] = sync("train");
  sync::WriteSyncedSession(dir / "train.h5", train_descriptor, train_sync, provenance);
  const estimation::TrainingSet train = estimation::ReadSession(dir / "train.h5");
  const sync::SyncResult test = sync("test").second;
  std::vector<std::vector<runtime::Contact>> replay, every;
  for (Eigen::Index r = 0; r < test.contact.rows(); ++r) {
    std::vector<runtime::Contact> f;
    for (int k = 0; k < 5; ++k)
      if (test.contact(r, k)) f.push_back({test.contact_id(r, k), test.touch_in(r, 2 * k), test.touch_in(r, 2 * k + 1)});
    if (f.size() >= 2) replay.push_back(f);
  }
  // New ids in every frame, over as many frames as are timed (ids never repeat).
  for (int i = 0; i < frames_n + warmup; ++i) {
    auto f = replay[static_cast<std::size_t>(i) % replay.size()];
    for (std::size_t c = 0; c < f.size(); ++c) f[c].id = 10 * static_cast<std::int64_t>(i) + static_cast<std::int64_t>(c);
    every.push_back(f);
  }
  estimation::EncoderFitOptions fit;
  fit.encoding = estimation::Encoding::kQuadratic;
  const auto model = estimation::TrainEncodingModel(train, fit);
  const auto est_data = exporter::ToRuntimeEstimation(model, io::DeviceGeometry::IPad2(), {}, Provenance{});
  runtime::WriteRuntimeFile((dir / "quadratic.hprt").string(), est_data.ToFile());
  WriteFrames(dir / "replay.bin", replay);
  WriteFrames(dir / "every.bin", every);
  const auto gaze = runtime::test::MakeGraspModel(17, 3, 64, 1, 50, true, false);
  const auto vr = runtime::test::MakeGraspModel(17, 27, 64, 1, 50, false, false);
  runtime::WriteRuntimeFile((dir / "gaze.hprt").string(), gaze.ToFile());
  runtime::WriteRuntimeFile((dir / "vr.hprt").string(), vr.ToFile());
  // Gaze samples keep the validity flag valid (invalid frames are cheaper); NaNs of invalid
  // frames would be refused for VR, whose samples have no flag.
  auto gaze_samples = runtime::test::RandomSamples(gaze, 1000, 3);
  for (auto& s : gaze_samples)
    if (s[2] == 0.0f) s = {1.0f, 2.0f, 1.0f};
  auto vr_samples = runtime::test::RandomSamples(vr, 1000, 4);
  for (const auto& [name, samples] : {std::pair{"gaze.bin", &gaze_samples}, std::pair{"vr.bin", &vr_samples}}) {
    std::ofstream out(dir / name, std::ios::binary);
    for (const auto& s : *samples) {
      Put<std::int32_t>(out, static_cast<std::int32_t>(s.size()));
      for (float v : s) Put<float>(out, v);
    }
  }

  // --- C++: the class and the C ABI ---
  std::map<std::string, std::pair<Stats, Stats>> cxx;  // class, C ABI
  auto estimate = [&](const std::string& name, const std::vector<std::vector<runtime::Contact>>& frames) {
    std::vector<double> pose(48), t_class, t_abi;
    runtime::StreamingEstimator est(std::make_shared<const runtime::EstimationModel>(est_data));
    runtime::FrameInfo info;
    for (int i = 0; i < warmup; ++i) {
      const auto& f = frames[static_cast<std::size_t>(i) % frames.size()];
      est.Update(f.data(), static_cast<int>(f.size()), pose.data(), &info);
    }
    est.Reset();
    for (int i = 0; i < frames_n; ++i) {
      const auto& f = frames[static_cast<std::size_t>(i) % frames.size()];
      const double t0 = NowUs();
      est.Update(f.data(), static_cast<int>(f.size()), pose.data(), &info);
      t_class.push_back(NowUs() - t0);
    }
    hp_model* m = nullptr;
    hp_estimator* e = nullptr;
    if (hp_model_load((dir / "quadratic.hprt").c_str(), &m) != HP_OK || hp_estimator_create(m, &e) != HP_OK) {
      std::fprintf(stderr, "C ABI: %s\n", hp_last_error());
      std::exit(1);
    }
    hp_frame_info fi;
    for (int i = 0; i < warmup; ++i) {
      const auto& f = frames[static_cast<std::size_t>(i) % frames.size()];
      hp_estimator_update(e, reinterpret_cast<const hp_contact*>(f.data()), static_cast<int>(f.size()), pose.data(), 48, &fi);
    }
    hp_estimator_reset(e);
    for (int i = 0; i < frames_n; ++i) {
      const auto& f = frames[static_cast<std::size_t>(i) % frames.size()];
      const double t0 = NowUs();
      hp_estimator_update(e, reinterpret_cast<const hp_contact*>(f.data()), static_cast<int>(f.size()), pose.data(), 48, &fi);
      t_abi.push_back(NowUs() - t0);
    }
    std::vector<double> t_empty;
    for (int i = 0; i < frames_n; ++i) {
      const double t0 = NowUs();
      hp_estimator_update(e, nullptr, 0, pose.data(), 48, &fi);
      t_empty.push_back(NowUs() - t0);
    }
    hp_estimator_free(e);
    hp_model_free(m);
    cxx[name] = {Percentiles(t_class), Percentiles(t_abi)};
    cxx[name + "_empty_frame"] = {Stats{-1, -1}, Percentiles(t_empty)};
  };
  estimate("estimation_replay", replay);
  estimate("estimation_relabel_every_frame", every);
  auto predict = [&](const std::string& name, const runtime::GraspModelData& data, const fs::path& file,
                     const std::vector<std::vector<float>>& samples, runtime::PredictionMode mode) {
    std::vector<float> like(3);
    std::vector<double> t_class, t_abi;
    runtime::StreamingPredictor p(std::make_shared<const runtime::GraspModel>(data), mode);
    const int ch = data.num_channels();
    for (int i = 0; i < warmup; ++i) p.Update(samples[static_cast<std::size_t>(i) % samples.size()].data(), ch, like.data());
    p.Reset();
    for (int i = 0; i < frames_n; ++i) {
      const auto& s = samples[static_cast<std::size_t>(i) % samples.size()];
      const double t0 = NowUs();
      p.Update(s.data(), ch, like.data());
      t_class.push_back(NowUs() - t0);
    }
    hp_model* m = nullptr;
    hp_predictor* h = nullptr;
    if (hp_model_load(file.c_str(), &m) != HP_OK || hp_predictor_create(m, static_cast<int>(mode), &h) != HP_OK) {
      std::fprintf(stderr, "C ABI: %s\n", hp_last_error());
      std::exit(1);
    }
    for (int i = 0; i < warmup; ++i) hp_predictor_update(h, samples[static_cast<std::size_t>(i) % samples.size()].data(), ch, like.data(), 3);
    hp_predictor_reset(h);
    for (int i = 0; i < frames_n; ++i) {
      const auto& s = samples[static_cast<std::size_t>(i) % samples.size()];
      const double t0 = NowUs();
      hp_predictor_update(h, s.data(), ch, like.data(), 3);
      t_abi.push_back(NowUs() - t0);
    }
    hp_predictor_free(h);
    hp_model_free(m);
    cxx[name] = {Percentiles(t_class), Percentiles(t_abi)};
  };
  predict("gaze_windowed", gaze, dir / "gaze.hprt", gaze_samples, runtime::PredictionMode::kWindowed);
  predict("gaze_streaming", gaze, dir / "gaze.hprt", gaze_samples, runtime::PredictionMode::kStreaming);
  predict("vr_combined_windowed", vr, dir / "vr.hprt", vr_samples, runtime::PredictionMode::kWindowed);
  predict("vr_combined_streaming", vr, dir / "vr.hprt", vr_samples, runtime::PredictionMode::kStreaming);

  // --- C#: the same frames through the binding under Mono ---
  std::ostringstream cmd;
  cmd << "env LD_LIBRARY_PATH=" << HANDPOSE_CSHARP_NATIVE_DIR << " " << HANDPOSE_MONO << " " << HANDPOSE_CSHARP_BENCH << " "
      << frames_n << " " << warmup;
  const auto d = dir.string();
  cmd << " estimate estimation_replay " << d << "/quadratic.hprt " << d << "/replay.bin";
  cmd << " estimate estimation_relabel_every_frame " << d << "/quadratic.hprt " << d << "/every.bin";
  cmd << " predict gaze_windowed " << d << "/gaze.hprt windowed " << d << "/gaze.bin";
  cmd << " predict gaze_streaming " << d << "/gaze.hprt streaming " << d << "/gaze.bin";
  cmd << " predict vr_combined_windowed " << d << "/vr.hprt windowed " << d << "/vr.bin";
  cmd << " predict vr_combined_streaming " << d << "/vr.hprt streaming " << d << "/vr.bin";
  std::map<std::string, Stats> cs;
  FILE* pipe = popen(cmd.str().c_str(), "r");
  if (pipe == nullptr) {
    std::fprintf(stderr, "cannot run mono\n");
    return 1;
  }
  char line[512];
  while (std::fgets(line, sizeof(line), pipe) != nullptr) {
    std::istringstream in(line);
    std::string name;
    long n = 0;
    Stats s;
    double max = 0;
    if (in >> name >> n >> s.p50 >> s.p99 >> max) cs[name] = s;
  }
  const int rc = pclose(pipe);
  fs::remove_all(dir);
  if (rc != 0 || cs.size() != cxx.size()) {
    std::fprintf(stderr, "the C# bench failed (exit %d, %zu of %zu streams)\n", rc, cs.size(), cxx.size());
    return 1;
  }
  std::printf("per-frame latency, us (thread CPU time; %d frames after %d warm-up; %zu replay frames, scale %.2f)\n",
              frames_n, warmup, replay.size(), scale);
  std::printf("| stream | C++ class p50 / p99 | C ABI from C++ p50 / p99 | C# P/Invoke p50 / p99 | C# / C ABI p50 |\n");
  std::printf("|---|---|---|---|---|\n");
  for (const char* name : {"estimation_replay", "estimation_relabel_every_frame", "estimation_replay_empty_frame",
                           "gaze_windowed", "gaze_streaming", "vr_combined_windowed", "vr_combined_streaming"}) {
    const auto& [cls, abi] = cxx.at(name);
    const Stats c = cs.at(name);
    char cls_text[64] = "-";
    if (cls.p50 >= 0) std::snprintf(cls_text, sizeof(cls_text), "%.2f / %.2f", cls.p50, cls.p99);
    std::printf("| %s | %s | %.2f / %.2f | %.2f / %.2f | %.2f |\n", name, cls_text, abi.p50, abi.p99, c.p50, c.p99,
                c.p50 / abi.p50);
  }
  return 0;
}
