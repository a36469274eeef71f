// Training throughput of the LSTM networks, side by side in one run: handpose with the fused
// LSTM, handpose with torch::nn::LSTM (lstm_kernel = "torch") and the same network in a plain
// PyTorch-Python loop (bench/training_peer.py on Debian's /usr/bin/python3, "gather" and
// "packed" variants), on the same data with the same number of samples, batch 32 and intra-op
// threads. Gaze: the repository's gaze config (L = 50, LSTM 64, dense 256-64). Combined: the
// thesis-sized setting of experiments/README (image branch = frozen small-CNN-shaped backbone,
// features cached: 2 x 2048 per frame at 64 px) with the same LSTM and head.
//   bench_training [--rounds 3] [--epochs 3] [--threads 1] [--networks gaze,combined]
//                  [--variants fused,torch,python]   (a subset: for a profiler)
//   bench_training --fold-estimate [--threads 1]   (CPU cost of a thesis-sized fold, below)
// Each round runs every variant once (interleaved, so load drift hits all alike); the table
// shows the median epoch time over rounds x epochs as samples/s and the ratios.
#include <algorithm>
#include <chrono>
#include <cmath>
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

#include <fmt/format.h>

#include "handpose/core/error.hpp"
#include "handpose/core/threads.hpp"
#include "handpose/core/rng.hpp"
#include "handpose/io/grasp_samples.hpp"
#include "handpose/prediction/train.hpp"

#ifndef HANDPOSE_BENCH_SOURCE_DIR
#error "HANDPOSE_BENCH_SOURCE_DIR must point at the source tree (for bench/training_peer.py)"
#endif

namespace {
namespace fs = std::filesystem;
namespace pred = handpose::prediction;
namespace io = handpose::io;

constexpr int kImageSide = 64;

// `trials` x 200 frames, 5 grasps + idle, gaze drifting to a class-dependent spot; with
// images, random 64 px frames and crops (the backbone's cost does not depend on content).
io::GraspSamples Data(int trials, bool images) {
  io::GraspSamples s;
  s.class_names = {"idle", "g1", "g2", "g3", "g4", "g5"};
  s.subject_names = {"s1"};
  s.object_names = {"o1"};
  handpose::Rng rng(5);
  const int frames = 200;
  if (images) s.image_height = s.image_width = s.crop_height = s.crop_width = kImageSide;
  std::vector<float> g;
  for (int t = 0; t < trials; ++t) {
    s.trial_names.push_back("t" + std::to_string(t));
    const int k = 1 + t % 5;
    for (int f = 0; f < frames; ++f) {
      const bool grasp = f >= frames / 3 && f < 2 * frames / 3;
      s.label.push_back(grasp ? k : 0);
      s.trial.push_back(t);
      s.subject.push_back(0);
      s.object.push_back(0);
      s.frame_index.push_back(f);
      s.touch_frame.push_back(frames / 2);
      s.time_s.push_back(f / 24.0);
      g.push_back(static_cast<float>((grasp ? 10 * k : 0) + rng.Normal(0, 5)));
      g.push_back(static_cast<float>((grasp ? -7 * k : 50) + rng.Normal(0, 5)));
      if (images)
        for (int pass = 0; pass < 2; ++pass)
          for (int i = 0; i < kImageSide * kImageSide * 3; ++i)
            (pass ? s.hand_crop : s.image).push_back(static_cast<std::uint8_t>(rng.UniformInt(0, 255)));
    }
  }
  s.gaze_rel.resize(s.size(), 2);
  for (std::int64_t i = 0; i < s.size(); ++i) {
    s.gaze_rel(i, 0) = g[2 * i];
    s.gaze_rel(i, 1) = g[2 * i + 1];
    s.gaze_valid.push_back(1);
  }
  return s;
}

// The small CNN's layout (3 x conv3x3+ReLU+pool2, 16-32-32) as a TorchScript file, so that the
// frozen features are computed once into a shared cache instead of after a pre-training run
// per measurement.
const char* kBackbone = R"PY(
import sys, torch
torch.manual_seed(0)
layers, c = [], 3
for w in [16, 32, 32]:
    layers += [torch.nn.Conv2d(c, w, 3, padding=1), torch.nn.ReLU(), torch.nn.MaxPool2d(2)]
    c = w
torch.jit.script(torch.nn.Sequential(*layers, torch.nn.Flatten()).eval()).save(sys.argv[1])
)PY";

std::string Run(const std::string& cmd) {
  FILE* p = popen(cmd.c_str(), "r");
  if (p == nullptr) throw handpose::Error("cannot run: " + cmd);
  std::string out;
  char buf[4096];
  while (std::fgets(buf, sizeof buf, p) != nullptr) out += buf;
  if (pclose(p) != 0) throw handpose::Error("failed (is python3-torch installed?): " + cmd);
  return out;
}

double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const auto n = v.size();
  return n == 0 ? 0.0 : (n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]));
}

struct Setup {
  std::string name;
  pred::NetworkConfig config;
  io::GraspSamples data;
  fs::path data_file, cache;
  int image_features = 0;
};

double CpuSeconds() { return handpose::ProcessCpuSeconds(); }

// --fold-estimate: the CPU cost of one thesis-sized fold (experiments/README: the bottles fold
// holding out O1, 44,746 training and 14,451 validation frames, 40 epochs, batch 32) per
// network, from measured pieces on synthetic data of the same shapes (per-batch and
// per-validation-frame costs do not depend on the data's content or size):
//   epoch CPU  = CPU(2 epochs) - CPU(1 epoch), no validation, N frames -> per batch;
//   validation = CPU(1 epoch + validation of N frames) - CPU(1 epoch)   -> per frame;
//   image networks' setup (unchanged by the LSTM kernels): one epoch of the scratch small CNN
//   (pre-training, per batch) + one backbone pass per frame of the recording (59,197).
// fold = setup + 40 x (1,399 batches + 14,451 validation frames).
int FoldEstimate(int threads) {
  constexpr double kTrain = 44746, kVal = 14451, kAll = 59197, kEpochs = 40, kBatch = 32;
  const fs::path work = fs::temp_directory_path() / ("handpose_bench_fold_" + std::to_string(::getpid()));
  fs::create_directories(work);
  const fs::path configs = fs::path(HANDPOSE_BENCH_SOURCE_DIR) / "configs/train";
  const auto backbone = work / "small_cnn.pt";
  std::ofstream(work / "backbone.py") << kBackbone;
  Run("/usr/bin/python3 " + (work / "backbone.py").string() + " " + backbone.string());
  const auto gaze = Data(20, false), images = Data(5, true);
  const auto cache = work / "features.h5";
  auto cpu_of = [&](pred::TrainOptions o, const io::GraspSamples& d, bool validate) {
    fs::remove_all(o.out_dir);
    const double t0 = CpuSeconds();
    pred::TrainNetwork(o, d, validate ? &d : nullptr);
    return CpuSeconds() - t0;
  };
  auto options = [&](pred::NetworkConfig c, const char* kernel, int epochs) {
    pred::TrainOptions o;
    o.config = c;
    o.config.lstm_kernel = kernel;
    o.config.epochs = epochs;
    o.threads = threads;
    o.show_progress = false;
    o.out_dir = work / "run";
    o.feature_cache = cache;
    return o;
  };
  // Setup pieces of the image networks: the scratch small CNN's training batch at 64 px and
  // one backbone pass per frame (the feature cache filled from empty).
  pred::NetworkConfig scratch = pred::LoadConfigFile(configs / "hand.toml");
  scratch.image_size = kImageSide;
  scratch.backbone = "small";
  scratch.backbone_training = "scratch";
  const double n_img = static_cast<double>(images.size());
  const double batches_img = std::ceil(n_img / kBatch);
  const double pre_batch = (cpu_of(options(scratch, "torch", 2), images, false) -
                            cpu_of(options(scratch, "torch", 1), images, false)) / batches_img;
  pred::NetworkConfig frozen = pred::LoadConfigFile(configs / "hand.toml");
  frozen.backbone = "torchscript";
  frozen.backbone_weights = backbone.string();
  frozen.backbone_training = "frozen";
  frozen.image_size = kImageSide;
  fs::remove(cache);
  const double cold = cpu_of(options(frozen, "torch", 1), images, false);
  const double warm = cpu_of(options(frozen, "torch", 1), images, false);
  const double feature_frame = (cold - warm) / n_img;
  const double setup_img = kTrain / kBatch * pre_batch + kAll * feature_frame;
  std::printf("thesis-sized fold, CPU time per piece (measured) and per fold (extrapolated), %d thread(s)\n", threads);
  std::printf("image setup: scratch small CNN %.1f ms/batch (pre-training epoch %.1f min), backbone %.2f ms/frame "
              "(%.1f min for %.0f frames)\n",
              1e3 * pre_batch, kTrain / kBatch * pre_batch / 60, 1e3 * feature_frame, kAll * feature_frame / 60, kAll);
  std::printf("%-9s %-6s %12s %14s %12s %14s\n", "network", "kernel", "ms/batch", "val ms/frame", "setup min",
              "fold CPU-min");
  for (const char* name : {"gaze", "hand", "combined"}) {
    pred::NetworkConfig c = pred::LoadConfigFile(configs / (std::string(name) + ".toml"));
    const bool img = pred::UsesImages(c.kind);
    if (img) {  // as measured in docs/prediction.md: frozen after pre-training, features cached
      c.backbone = "torchscript";
      c.backbone_weights = backbone.string();
      c.backbone_training = "frozen";
      c.image_size = kImageSide;
    }
    const auto& d = img ? images : gaze;
    const double n = static_cast<double>(d.size()), batches = std::ceil(n / kBatch);
    for (const char* kernel : {"fused", "torch"}) {
      const double one = cpu_of(options(c, kernel, 1), d, false);
      const double two = cpu_of(options(c, kernel, 2), d, false);
      const double val = cpu_of(options(c, kernel, 1), d, true);
      const double per_batch = (two - one) / batches, per_val = std::max(0.0, val - one) / n;
      const double setup = img ? setup_img : 0.0;
      const double fold = setup + kEpochs * (std::ceil(kTrain / kBatch) * per_batch + kVal * per_val);
      std::printf("%-9s %-6s %12.2f %14.3f %12.1f %14.1f\n", name, kernel, 1e3 * per_batch, 1e3 * per_val, setup / 60,
                  fold / 60);
    }
  }
  fs::remove_all(work);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  int rounds = 3, epochs = 3, threads = 1;
  std::string networks = "gaze,combined", variants = "fused,torch,python";
  for (int i = 1; i < argc; ++i)
    if (std::string(argv[i]) == "--fold-estimate") {
      for (int j = 1; j + 1 < argc; ++j)
        if (std::string(argv[j]) == "--threads") threads = std::max(1, std::atoi(argv[j + 1]));
      try {
        return FoldEstimate(threads);
      } catch (const std::exception& e) {
        std::fprintf(stderr, "bench_training: %s\n", e.what());
        return 1;
      }
    }
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string k = argv[i], v = argv[i + 1];
    if (k == "--rounds") rounds = std::max(1, std::atoi(v.c_str()));
    else if (k == "--epochs") epochs = std::max(1, std::atoi(v.c_str()));
    else if (k == "--threads") threads = std::max(1, std::atoi(v.c_str()));
    else if (k == "--networks") networks = v;
    else if (k == "--variants") variants = v;  // a subset, e.g. for a profiler
    else {
      std::fprintf(stderr, "usage: bench_training [--rounds N] [--epochs N] [--threads N] [--networks gaze,combined]\n");
      return 2;
    }
  }
  try {
    const fs::path work = fs::temp_directory_path() / ("handpose_bench_training_" + std::to_string(::getpid()));
    fs::create_directories(work);
    const fs::path peer = fs::path(HANDPOSE_BENCH_SOURCE_DIR) / "bench" / "training_peer.py";
    std::vector<Setup> setups;
    if (networks.find("gaze") != std::string::npos) {
      Setup s;
      s.name = "gaze";
      s.config = pred::LoadConfigFile(fs::path(HANDPOSE_BENCH_SOURCE_DIR) / "configs/train/gaze.toml");
      s.data = Data(20, false);
      setups.push_back(std::move(s));
    }
    if (networks.find("combined") != std::string::npos) {
      Setup s;
      s.name = "combined";
      s.config = pred::LoadConfigFile(fs::path(HANDPOSE_BENCH_SOURCE_DIR) / "configs/train/combined.toml");
      const auto backbone = work / "small_cnn.pt";
      std::ofstream(work / "backbone.py") << kBackbone;
      Run("/usr/bin/python3 " + (work / "backbone.py").string() + " " + backbone.string());
      s.config.backbone = "torchscript";
      s.config.backbone_weights = backbone.string();
      s.config.backbone_training = "frozen";
      s.config.image_size = kImageSide;
      s.data = Data(10, true);
      s.cache = work / "features.h5";
      s.image_features = 2 * 32 * (kImageSide / 8) * (kImageSide / 8);
      setups.push_back(std::move(s));
    }
    std::map<std::string, std::vector<double>> times;  // "net/variant" -> epoch seconds
    for (auto& s : setups) {
      s.config.epochs = epochs;
      s.data_file = work / (s.name + ".h5");
      io::WriteGraspSamples(s.data_file, s.data);
      if (!s.cache.empty()) {  // fill the feature cache once, outside the measurements
        pred::TrainOptions o;
        o.config = s.config;
        o.config.epochs = 1;
        o.threads = threads;
        o.show_progress = false;
        o.out_dir = work / "warm";
        o.feature_cache = s.cache;
        pred::TrainNetwork(o, s.data, nullptr);
      }
    }
    for (int r = 0; r < rounds; ++r) {
      for (auto& s : setups) {
        for (const char* kernel : {"fused", "torch"}) {
          if (variants.find(kernel) == std::string::npos) continue;
          pred::TrainOptions o;
          o.config = s.config;
          o.config.lstm_kernel = kernel;
          o.threads = threads;
          o.show_progress = false;
          o.out_dir = work / (s.name + "_" + kernel);
          o.feature_cache = s.cache;
          fs::remove_all(o.out_dir);
          for (const auto& m : pred::TrainNetwork(o, s.data, nullptr).history)
            times[s.name + "/" + kernel].push_back(m.seconds);
        }
        for (const char* mode : {"gather", "packed"}) {
          if (variants.find("python") == std::string::npos) continue;
          std::string dense;
          for (int w : s.config.dense) dense += (dense.empty() ? "" : ",") + std::to_string(w);
          const auto cmd = fmt::format(
              "/usr/bin/python3 {} {} --network {} --mode {} --threads {} --epochs {} --seq-len {} --hidden {} "
              "--dense {} --batch {} --lr {} --image-features {}",
              peer.string(), s.data_file.string(), s.name, mode, threads, epochs, s.config.sequence_length,
              s.config.lstm_hidden, dense, s.config.batch_size, s.config.learning_rate, s.image_features);
          std::istringstream in(Run(cmd));
          double t = 0;
          int got = 0;
          while (in >> t) {
            times[s.name + "/python-" + mode].push_back(t);
            ++got;
          }
          if (got != epochs) throw handpose::Error("peer printed " + std::to_string(got) + " epoch times: " + cmd);
        }
      }
    }
    fs::remove_all(work);
    std::printf("training throughput, samples/s (median epoch over %d rounds x %d epochs), %d thread(s)\n", rounds,
                epochs, threads);
    std::printf("%-9s %8s | %14s %14s %14s %14s | %10s %10s %10s\n", "network", "samples", "handpose fused",
                "handpose torch", "python gather", "python packed", "fused/py", "fused/tlstm", "tlstm/py");
    for (const auto& s : setups) {
      const double n = static_cast<double>(s.data.size());
      auto rate = [&](const std::string& v) { return n / Median(times[s.name + "/" + v]); };
      const double fused = rate("fused"), torch_lstm = rate("torch");
      const double python = std::max(rate("python-gather"), rate("python-packed"));  // the faster peer
      if (variants != "fused,torch,python") {
        std::printf("%-9s %8.0f | %14.0f %14.0f (partial run)\n", s.name.c_str(), n, fused, torch_lstm);
        continue;
      }
      std::printf("%-9s %8.0f | %14.0f %14.0f %14.0f %14.0f | %9.2fx %9.2fx %9.2fx\n", s.name.c_str(), n, fused,
                  torch_lstm, rate("python-gather"), rate("python-packed"), fused / python, fused / torch_lstm,
                  torch_lstm / python);
    }
    std::printf("(fused/py and tlstm/py against the faster of the two PyTorch-Python variants)\n");
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bench_training: %s\n", e.what());
    return 1;
  }
  return 0;
}
