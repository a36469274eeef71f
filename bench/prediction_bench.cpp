// Training throughput of the gaze network (DefaultConfig: L = 50, LSTM 64, dense 256-64,
// batch 32, SGD Nesterov) in samples/s, against the same architecture, data, window
// rule and thread count in PyTorch; and one hand-image epoch with a warm feature cache vs one
// that runs the frozen backbone. Times are the epoch loop only (manual time), both sides.
//   bench_prediction --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
//                    --benchmark_enable_random_interleaving=true  (load drifts: interleave)
// HANDPOSE_BENCH_THREADS sets the intra-op threads of both sides (default 1).
#include <benchmark/benchmark.h>

#include <chrono>
#include <cmath>
#include <ctime>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>

#include <nlohmann/json.hpp>

#include "handpose/core/atomic_file.hpp"
#include "handpose/core/threads.hpp"
#include "handpose/core/error.hpp"
#include "handpose/core/rng.hpp"
#include "handpose/io/grasp_samples.hpp"
#include "handpose/prediction/train.hpp"

namespace {
namespace fs = std::filesystem;
namespace pred = handpose::prediction;
namespace io = handpose::io;

int Threads() {
  const char* t = std::getenv("HANDPOSE_BENCH_THREADS");
  return t ? std::max(1, std::atoi(t)) : 1;
}

fs::path WorkDir() {
  static const fs::path dir = [] {
    auto d = fs::temp_directory_path() / ("handpose_bench_prediction_" + std::to_string(::getpid()));
    fs::create_directories(d);
    return d;
  }();
  return dir;
}

// 20 trials x 200 frames, 5 grasps + idle, gaze drifting to a class-dependent spot.
io::GraspSamples GazeData(bool images) {
  io::GraspSamples s;
  s.class_names = {"idle", "g1", "g2", "g3", "g4", "g5"};
  s.subject_names = {"s1"};
  s.object_names = {"o1"};
  handpose::Rng rng(5);
  const int trials = images ? 8 : 20, frames = images ? 100 : 200, side = 32;
  if (images) s.image_height = s.image_width = s.crop_height = s.crop_width = side;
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
          for (int i = 0; i < side * side * 3; ++i)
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

const io::GraspSamples& Gaze() {
  static const io::GraspSamples s = GazeData(false);
  return s;
}

void BM_GazeTrainEpoch_Handpose(benchmark::State& state) {
  pred::TrainOptions o;
  o.config = pred::DefaultConfig(pred::NetworkKind::kGaze);
  o.config.epochs = 1;
  o.threads = Threads();
  o.show_progress = false;
  o.out_dir = WorkDir() / "gaze_model";
  double samples = 0;
  for (auto _ : state) {
    const auto r = pred::TrainNetwork(o, Gaze(), nullptr);
    state.SetIterationTime(r.history[0].seconds);
    samples += static_cast<double>(Gaze().size());
  }
  state.counters["samples_per_s"] = benchmark::Counter(samples, benchmark::Counter::kIsRate);
  state.counters["threads"] = o.threads;
}
BENCHMARK(BM_GazeTrainEpoch_Handpose)->UseManualTime()->Unit(benchmark::kMillisecond)->Iterations(3);

// The same network in PyTorch: LSTM(3, 64) from explicit zero states on windows of the last
// 50 rows of the trial (shorter at the trial start), 256-64-6 head (until issue 15 this peer
// had a 64-32-6 head, smaller than ours), weighted CE with Keras
// semantics, SGD Nesterov 0.9 with time decay; one epoch per call, loop time only. Two ways to
// take each row's last state: "packed" (pack_padded_sequence, the idiomatic PyTorch way) and
// "gather" (unpacked LSTM, output at each row's last valid step: what handpose does, see
// GraspNetImpl::SequenceVector). Same function, same work per step; packed is O(T^2) in
// backward on CPU (libtorch 1.13).
const char* kPyTorchGaze = R"PY(
import sys, time, h5py, numpy as np, torch
path, threads, epochs, mode = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), sys.argv[4]
torch.set_num_threads(threads)
torch.manual_seed(1)
f = h5py.File(path, 'r')
g = f['frames/gaze_rel'][...].astype(np.float32); v = f['frames/gaze_valid'][...].astype(np.float32)
lab = torch.from_numpy(f['frames/label'][...].astype(np.int64)); tr = f['frames/trial'][...]
x = np.concatenate([g, v[:, None]], 1)
m, s = x[:, :2].mean(0), x[:, :2].std(0)
x[:, :2] = (x[:, :2] - m) / s
x = torch.from_numpy(x * v[:, None])
n, L = len(lab), 50
begin = np.zeros(n, np.int64)
start = 0
for i in range(n):
    if i > 0 and tr[i] != tr[i - 1]: start = i
    begin[i] = max(start, i + 1 - L)
C = int(lab.max()) + 1
class Net(torch.nn.Module):
    def __init__(self):
        super().__init__()
        self.lstm = torch.nn.LSTM(3, 64, 1, batch_first=True)
        self.head = torch.nn.Sequential(torch.nn.Linear(64, 256), torch.nn.ReLU(), torch.nn.Linear(256, 64),
                                        torch.nn.ReLU(), torch.nn.Linear(64, C))
    def forward(self, seq, lengths):
        b = seq.shape[0]
        h0 = torch.zeros(1, b, 64); c0 = torch.zeros(1, b, 64)
        if mode == 'gather':  # what handpose does: unpacked, each row's output at its last step
            out, _ = self.lstm(seq, (h0, c0))
            return self.head(out.gather(1, (lengths - 1).view(b, 1, 1).expand(b, 1, 64)).squeeze(1))
        if bool((lengths == seq.shape[1]).all()):
            _, (h, _) = self.lstm(seq, (h0, c0))
        else:
            p = torch.nn.utils.rnn.pack_padded_sequence(seq, lengths, batch_first=True, enforce_sorted=False)
            _, (h, _) = self.lstm(p, (h0, c0))
        return self.head(h[-1])
net = Net()
opt = torch.optim.SGD(net.parameters(), lr=1e-2, momentum=0.9, nesterov=True)
w = torch.ones(C); w[0] = 0.2
step = 0
times = []
for e in range(epochs):
    order = np.random.default_rng(e).permutation(n)
    t0 = time.perf_counter()
    for b0 in range(0, n, 32):
        rows = order[b0:b0 + 32]
        lengths = rows + 1 - begin[rows]
        T = int(lengths.max())
        idx = np.minimum(begin[rows][:, None] + np.arange(T)[None, :], rows[:, None])
        seq = x[torch.from_numpy(idx.reshape(-1))].view(len(rows), T, 3)
        for group in opt.param_groups: group['lr'] = 1e-2 / (1 + 1e-6 * step)
        opt.zero_grad()
        logits = net(seq, torch.from_numpy(lengths))
        y = lab[torch.from_numpy(rows)]
        loss = (torch.nn.functional.cross_entropy(logits, y, reduction='none') * w[y]).mean()
        loss.backward(); opt.step(); step += 1
        loss.item()
    times.append(time.perf_counter() - t0)
print(' '.join('%.6f' % t for t in times))
)PY";

void BM_GazeTrainEpoch_PyTorch(benchmark::State& state, const char* mode) {
  const auto data = WorkDir() / "gaze.h5";
  if (!fs::exists(data)) io::WriteGraspSamples(data, Gaze());
  const auto script = WorkDir() / "gaze_pytorch.py";
  std::ofstream(script) << kPyTorchGaze;
  const int iters = static_cast<int>(state.max_iterations);
  const std::string cmd = "/usr/bin/python3 " + script.string() + " " + data.string() + " " +
                          std::to_string(Threads()) + " " + std::to_string(iters) + " " + mode;
  FILE* p = popen(cmd.c_str(), "r");
  std::vector<double> times;
  double t = 0;
  while (p != nullptr && std::fscanf(p, "%lf", &t) == 1) times.push_back(t);
  if (p == nullptr || pclose(p) != 0 || static_cast<int>(times.size()) != iters) {
    state.SkipWithError("python3 + torch failed (is python3-torch installed?)");
    for (auto _ : state) state.SetIterationTime(1);
    return;
  }
  std::size_t k = 0;
  double samples = 0;
  for (auto _ : state) {
    state.SetIterationTime(times[k++]);
    samples += static_cast<double>(Gaze().size());
  }
  state.counters["samples_per_s"] = benchmark::Counter(samples, benchmark::Counter::kIsRate);
  state.counters["threads"] = Threads();
}
BENCHMARK_CAPTURE(BM_GazeTrainEpoch_PyTorch, packed, "packed")
    ->UseManualTime()
    ->Unit(benchmark::kMillisecond)
    ->Iterations(3);
BENCHMARK_CAPTURE(BM_GazeTrainEpoch_PyTorch, gather, "gather")
    ->UseManualTime()
    ->Unit(benchmark::kMillisecond)
    ->Iterations(3);

// Hand image network on a frozen TorchScript backbone (a VGG-like 3-block conv stack at 64 px,
// scripted by Debian's Python): one epoch with every feature cached vs one that recomputes
// them (empty cache). Wall time of TrainNetwork, both.
const char* kBackbone = R"PY(
import sys, torch
torch.manual_seed(0)
layers = []
c = 3
for w in [32, 64, 128]:
    layers += [torch.nn.Conv2d(c, w, 3, padding=1), torch.nn.ReLU(), torch.nn.Conv2d(w, w, 3, padding=1),
               torch.nn.ReLU(), torch.nn.MaxPool2d(2)]
    c = w
torch.jit.script(torch.nn.Sequential(*layers).eval()).save(sys.argv[1])
)PY";

void HandEpoch(benchmark::State& state, bool cached) {
  static const io::GraspSamples data = GazeData(true);
  const auto backbone = WorkDir() / "backbone.pt";
  if (!fs::exists(backbone)) {
    const auto script = WorkDir() / "backbone.py";
    std::ofstream(script) << kBackbone;
    if (std::system(("/usr/bin/python3 " + script.string() + " " + backbone.string()).c_str()) != 0) {
      state.SkipWithError("python3 + torch failed");
      for (auto _ : state) {}
      return;
    }
  }
  pred::TrainOptions o;
  o.config = pred::DefaultConfig(pred::NetworkKind::kHand);
  o.config.backbone = "torchscript";
  o.config.backbone_weights = backbone.string();
  o.config.image_size = 64;
  o.config.epochs = 1;
  o.threads = Threads();
  o.show_progress = false;
  o.out_dir = WorkDir() / "hand_model";
  const auto cache = WorkDir() / "hand_cache.h5";
  if (cached) {
    o.feature_cache = cache;
    pred::TrainNetwork(o, data, nullptr);  // warm
  }
  static int cold_runs = 0;  // repetitions re-enter: every cold run needs a new cache file
  for (auto _ : state) {
    if (!cached) {
      o.feature_cache = WorkDir() / ("cold_" + std::to_string(cold_runs++) + ".h5");
      fs::remove(o.feature_cache);
    }
    const auto r = pred::TrainNetwork(o, data, nullptr);
    benchmark::DoNotOptimize(r.history.size());
  }
  state.counters["frames"] = static_cast<double>(data.size());
}
void BM_HandEpoch_CachedFeatures(benchmark::State& state) { HandEpoch(state, true); }
void BM_HandEpoch_BackbonePass(benchmark::State& state) { HandEpoch(state, false); }
BENCHMARK(BM_HandEpoch_CachedFeatures)->Unit(benchmark::kMillisecond)->Iterations(3);
BENCHMARK(BM_HandEpoch_BackbonePass)->Unit(benchmark::kMillisecond)->Iterations(3);

// Thesis-scale fold, only with HANDPOSE_BENCH_SAMPLES = a prepared sample file (e.g. the
// simulated bottles recording at scale 1, 64 px): leave-one-object-out fold 1 (validation =
// trials whose first frame shows object 0), thesis defaults of each network. Measures
// HANDPOSE_BENCH_BATCHES (default 60) training batches and, in a second run on a few training
// trials that cover every class, one validation pass over the whole validation split plus the
// checkpoints, and extrapolates: epoch = batches_per_epoch x s/batch + validation +
// checkpoints; fold = setup + 40 epochs. Counters: wall seconds and the process's CPU share.
double CpuSeconds() { return handpose::ProcessCpuSeconds(); }

void ThesisFold(benchmark::State& state, pred::NetworkKind kind) {
  const char* path = std::getenv("HANDPOSE_BENCH_SAMPLES");
  if (path == nullptr) {
    state.SkipWithError("set HANDPOSE_BENCH_SAMPLES to a sample file");
    for (auto _ : state) {}
    return;
  }
  static const io::GraspSamples all = io::ReadGraspSamples(path);
  const auto spans = io::TrialSpans(all);
  std::vector<bool> is_val(all.trial_names.size(), false);
  for (const auto& span : spans)
    is_val[static_cast<std::size_t>(span.trial)] = all.object[static_cast<std::size_t>(span.begin)] == 0;
  std::vector<bool> is_train(is_val.size());
  for (std::size_t t = 0; t < is_val.size(); ++t) is_train[t] = !is_val[t];
  const auto train = io::SelectTrials(all, is_train);
  const auto val = io::SelectTrials(all, is_val);
  // Few training trials with every class (the training run refuses a missing class).
  std::vector<bool> few(is_val.size(), false), seen(static_cast<std::size_t>(all.num_classes()), false);
  for (const auto& span : spans) {
    if (is_val[static_cast<std::size_t>(span.trial)]) continue;
    bool adds = false;
    for (auto i = span.begin; i < span.end; ++i) adds = adds || !seen[static_cast<std::size_t>(all.label[static_cast<std::size_t>(i)])];
    if (!adds) continue;
    few[static_cast<std::size_t>(span.trial)] = true;
    for (auto i = span.begin; i < span.end; ++i) seen[static_cast<std::size_t>(all.label[static_cast<std::size_t>(i)])] = true;
  }
  const auto few_train = io::SelectTrials(all, few);
  const char* nb = std::getenv("HANDPOSE_BENCH_BATCHES");
  const int batches = nb ? std::max(1, std::atoi(nb)) : 60;

  pred::TrainOptions o;
  o.config = pred::DefaultConfig(kind);
  o.threads = Threads();
  o.show_progress = false;
  o.seed = 1;
  const int epochs = o.config.epochs;
  for (auto _ : state) {
    // Run A: `batches` training batches of the real fold (interrupted as by Ctrl-C).
    o.out_dir = WorkDir() / ("fold_" + pred::NetworkName(kind));
    fs::remove_all(o.out_dir);
    o.interrupt_after_batches = batches;
    const double cpu_a = CpuSeconds();
    const auto wall_a = std::chrono::steady_clock::now();
    try {
      pred::TrainNetwork(o, train, &val);
    } catch (const handpose::Interrupted&) {
    }
    const double run_a_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_a).count();
    const double run_a_cpu = CpuSeconds() - cpu_a;
    const auto st = nlohmann::json::parse(handpose::ReadFile(o.out_dir / "train_state.json"));
    const double loop_s = st.at("partial").at("seconds").get<double>();
    // Run B: one epoch on the few trials, validated on the whole validation split.
    o.out_dir = WorkDir() / ("fold_end_" + pred::NetworkName(kind));
    fs::remove_all(o.out_dir);
    o.interrupt_after_batches = -1;
    o.config.epochs = 1;
    const auto r = pred::TrainNetwork(o, few_train, &val);
    o.config.epochs = epochs;
    const auto& m = r.history.at(0);
    const double per_batch = loop_s / batches;
    const double batches_per_epoch = std::ceil(static_cast<double>(train.size()) / o.config.batch_size);
    const double epoch_s = batches_per_epoch * per_batch + m.validation_seconds + m.checkpoint_seconds;
    const double setup_s = run_a_s - loop_s;
    state.SetIterationTime(run_a_s);
    state.counters["train_frames"] = static_cast<double>(train.size());
    state.counters["val_frames"] = static_cast<double>(val.size());
    state.counters["s_per_batch"] = per_batch;
    state.counters["samples_per_s"] = o.config.batch_size / per_batch;
    state.counters["validation_s"] = m.validation_seconds;
    state.counters["checkpoint_s"] = m.checkpoint_seconds;
    state.counters["setup_s"] = setup_s;
    state.counters["epoch_s_extrapolated"] = epoch_s;
    state.counters["fold_40_epochs_h_extrapolated"] = (setup_s + epochs * epoch_s) / 3600;
    state.counters["cpu_share"] = run_a_cpu / run_a_s / o.threads;  // < 1: the cores were shared
    state.counters["threads"] = o.threads;
  }
}
void BM_ThesisFold_Hand(benchmark::State& state) { ThesisFold(state, pred::NetworkKind::kHand); }
void BM_ThesisFold_Gaze(benchmark::State& state) { ThesisFold(state, pred::NetworkKind::kGaze); }
void BM_ThesisFold_Combined(benchmark::State& state) { ThesisFold(state, pred::NetworkKind::kCombined); }
BENCHMARK(BM_ThesisFold_Hand)->UseManualTime()->Unit(benchmark::kSecond)->Iterations(1);
BENCHMARK(BM_ThesisFold_Gaze)->UseManualTime()->Unit(benchmark::kSecond)->Iterations(1);
BENCHMARK(BM_ThesisFold_Combined)->UseManualTime()->Unit(benchmark::kSecond)->Iterations(1);

}  // namespace

BENCHMARK_MAIN();
