// The training loop: SGD + Nesterov with Keras time decay, class-weighted cross-entropy,
// per-epoch validation, atomic checkpoints, exact resume from an epoch end or a mid-epoch
// interrupt (the data order of epoch e depends only on the seed and e).
#include <chrono>
#include <cmath>
#include <fstream>
#include <optional>

#include <fmt/format.h>

#include "handpose/core/atomic_file.hpp"
#include "handpose/core/error.hpp"
#include "handpose/core/logging.hpp"
#include "handpose/core/progress.hpp"
#include "handpose/core/rng.hpp"
#include "internal.hpp"

namespace handpose::prediction {
namespace fs = std::filesystem;
using internal::Batch;
using internal::GraspNet;
using internal::Inputs;

namespace {

std::string Src(const io::GraspSamples& s) { return s.source.empty() ? "<memory>" : s.source; }

void CheckData(const NetworkConfig& c, const io::GraspSamples& train, const io::GraspSamples* val) {
  io::ValidateGraspSamples(train);
  if (train.size() == 0) throw InputError::At(Src(train), "/frames", "training frames", "none");
  std::vector<std::int64_t> count(static_cast<std::size_t>(train.num_classes()), 0);
  for (auto l : train.label) ++count[static_cast<std::size_t>(l)];
  for (std::size_t k = 0; k < count.size(); ++k)
    if (count[k] == 0)
      throw InputError::At(Src(train), "/frames/label",
                           "every class in the training folds (the network cannot learn a class it never sees)",
                           fmt::format("no frame of class {} '{}'", k, train.class_names[k]));
  if (UsesSequence(c.kind))
    for (const auto& span : io::TrialSpans(train))
      if (span.end - span.begin < c.sequence_length)
        throw InputError::At(Src(train), fmt::format("trial '{}'", train.trial_names[static_cast<std::size_t>(span.trial)]),
                             fmt::format("at least sequence_length = {} frames", c.sequence_length),
                             fmt::format("{} frames (lower sequence_length or drop the trial)", span.end - span.begin));
  if (val != nullptr) {
    io::ValidateGraspSamples(*val);
    if (val->class_names != train.class_names)
      throw InputError::At(Src(*val), "/classes/names", "the training set's class names", "different ones");
  }
}

torch::Tensor ClassWeights(const NetworkConfig& c, std::int64_t classes) {
  auto w = torch::full({classes}, static_cast<float>(c.grasp_weight));
  w[0] = static_cast<float>(c.idle_weight);
  return w;
}

// Keras class_weight semantics: per-sample weight, mean over the batch (not over the weights).
torch::Tensor WeightedLoss(const torch::Tensor& logits, const torch::Tensor& labels, const torch::Tensor& w) {
  const auto ce = torch::nn::functional::cross_entropy(
      logits, labels, torch::nn::functional::CrossEntropyFuncOptions().reduction(torch::kNone));
  return (ce * w.index_select(0, labels)).mean();
}

std::vector<std::int64_t> EpochOrder(std::int64_t n, std::uint64_t seed, std::uint64_t stream) {
  std::vector<std::int64_t> order(static_cast<std::size_t>(n));
  for (std::int64_t i = 0; i < n; ++i) order[static_cast<std::size_t>(i)] = i;
  Rng rng = Rng::Derive(seed, stream);
  for (std::int64_t i = n - 1; i > 0; --i)
    std::swap(order[static_cast<std::size_t>(i)], order[static_cast<std::size_t>(rng.UniformInt(0, static_cast<int>(i)))]);
  return order;
}

double LearningRate(const NetworkConfig& c, std::int64_t step) {
  return c.learning_rate / (1.0 + c.lr_decay * static_cast<double>(step));
}

void SetLr(torch::optim::SGD& opt, double lr) {
  for (auto& group : opt.param_groups()) static_cast<torch::optim::SGDOptions&>(group.options()).lr(lr);
}

torch::optim::SGD MakeOptimizer(GraspNet& net, const NetworkConfig& c) {
  std::vector<torch::Tensor> params;
  for (auto& p : net->parameters())
    if (p.requires_grad()) params.push_back(p);
  return torch::optim::SGD(params, torch::optim::SGDOptions(c.learning_rate).momentum(c.momentum).nesterov(c.nesterov));
}

// Where an epoch stands (saved in a partial checkpoint).
struct EpochState {
  int epoch = 0;  // 0-based, in progress
  std::int64_t batch = 0;
  double loss_sum = 0, seconds = 0;
  std::int64_t correct = 0, count = 0;
};

nlohmann::json ToJson(const EpochMetrics& m) {
  auto num = [](double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); };
  return {{"epoch", m.epoch}, {"train_loss", num(m.train_loss)}, {"train_accuracy", num(m.train_accuracy)},
          {"val_loss", num(m.val_loss)}, {"val_error", num(m.val_error)}, {"val_grasp_error", num(m.val_grasp_error)},
          {"learning_rate", num(m.learning_rate)}, {"samples_per_s", num(m.samples_per_s)}, {"seconds", num(m.seconds)},
          {"validation_seconds", num(m.validation_seconds)}, {"checkpoint_seconds", num(m.checkpoint_seconds)}};
}

EpochMetrics MetricsFromJson(const nlohmann::json& j) {
  auto num = [&](const char* k) { return !j.contains(k) || j.at(k).is_null() ? kNaN : j.at(k).get<double>(); };
  EpochMetrics m;
  m.epoch = j.at("epoch").get<int>();
  m.train_loss = num("train_loss");
  m.train_accuracy = num("train_accuracy");
  m.val_loss = num("val_loss");
  m.val_error = num("val_error");
  m.val_grasp_error = num("val_grasp_error");
  m.learning_rate = num("learning_rate");
  m.samples_per_s = num("samples_per_s");
  m.seconds = num("seconds");
  return m;
}

std::string CsvLog(const std::vector<EpochMetrics>& history) {
  std::string out =
      "epoch,train_loss,train_accuracy,val_loss,val_error,val_grasp_error,learning_rate,samples_per_s,seconds,"
      "validation_seconds,checkpoint_seconds\n";
  auto num = [](double v) { return std::isfinite(v) ? fmt::format("{:.9g}", v) : std::string(); };
  for (const auto& m : history)
    out += fmt::format("{},{},{},{},{},{},{},{},{},{},{}\n", m.epoch, num(m.train_loss), num(m.train_accuracy),
                       num(m.val_loss), num(m.val_error), num(m.val_grasp_error), num(m.learning_rate),
                       num(m.samples_per_s), num(m.seconds), num(m.validation_seconds), num(m.checkpoint_seconds));
  return out;
}

struct Validation {
  double loss = kNaN;
  ErrorRates rates;
};

Validation Validate(GraspNet& net, const Inputs& in, const NetworkConfig& c, const io::GraspSamples& samples,
                    const torch::Tensor& weights) {
  Validation v;
  // Image networks: training-sized batches. 256 frames put ~130 MB activations per conv
  // layer in fresh mmap'ed pages on every batch (glibc maps blocks > 32 MB), and the page
  // faults took about a third of the validation pass (perf, 64 px small CNN).
  const auto logits = internal::ForwardAll(net, in, c, UsesImages(c.kind) ? c.batch_size : 256);
  torch::NoGradGuard no_grad;
  v.loss = WeightedLoss(logits, in.labels, weights).item<double>();
  const auto probs = torch::softmax(logits, 1).contiguous();
  Eigen::MatrixXf like(probs.size(0), probs.size(1));
  const auto a = probs.accessor<float, 2>();
  for (Eigen::Index r = 0; r < like.rows(); ++r)
    for (Eigen::Index k = 0; k < like.cols(); ++k) like(r, k) = a[r][k];
  v.rates = ScoreLikelihoods(like, samples);
  return v;
}

// Runs epochs [state.epoch, epochs) from `state`; `on_epoch` is called after each finished
// epoch, `on_interrupt` before Interrupted propagates (to save a partial checkpoint).
struct LoopHooks {
  std::function<void(const EpochMetrics&, std::int64_t step)> on_epoch;
  std::function<void(const EpochState&, std::int64_t step)> on_interrupt;
  std::int64_t interrupt_after_batches = -1;
  std::uint64_t order_stream = 0;
  std::string label = "training";
  bool show_progress = true;
};

void RunEpochs(GraspNet& net, torch::optim::SGD& opt, const NetworkConfig& c, int epochs, const Inputs& in,
               std::uint64_t seed, EpochState state, std::int64_t step, const LoopHooks& hooks,
               std::int64_t* batches_run) {
  const auto n = in.labels.size(0);
  const auto batches = (n + c.batch_size - 1) / c.batch_size;
  const auto weights = ClassWeights(c, net->dims.classes);
  net->train();
  for (int epoch = state.epoch; epoch < epochs; ++epoch) {
    const auto order = EpochOrder(n, seed, hooks.order_stream + static_cast<std::uint64_t>(epoch));
    std::unique_ptr<Progress> progress;
    if (hooks.show_progress)
      progress = std::make_unique<Progress>(fmt::format("{} epoch {}/{}", hooks.label, epoch + 1, epochs), n, "samples");
    const auto start = std::chrono::steady_clock::now();
    const double seconds_before = state.seconds;
    for (std::int64_t b = state.batch; b < batches; ++b) {
      if (InterruptRequested() || (hooks.interrupt_after_batches >= 0 && *batches_run >= hooks.interrupt_after_batches)) {
        state.batch = b;
        state.seconds = seconds_before + std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
        if (hooks.on_interrupt) hooks.on_interrupt(state, step);
        throw Interrupted();
      }
      const auto first = b * c.batch_size, last = std::min(n, first + c.batch_size);
      std::vector<std::int64_t> rows(order.begin() + first, order.begin() + last);
      const Batch batch = internal::MakeBatch(in, c, rows);
      SetLr(opt, LearningRate(c, step));
      opt.zero_grad();
      const auto logits = net->forward(batch.image_input, batch.seq, batch.lengths);
      const auto loss = WeightedLoss(logits, batch.labels, weights);
      loss.backward();
      opt.step();
      ++step;
      ++*batches_run;
      const auto m = last - first;
      state.loss_sum += loss.item<double>() * static_cast<double>(m);
      state.correct += (logits.argmax(1) == batch.labels).sum().item<std::int64_t>();
      state.count += m;
      if (progress) {
        progress->SetNote(fmt::format("loss {:.4f} acc {:.3f}", state.loss_sum / state.count,
                                      static_cast<double>(state.correct) / state.count));
        progress->Advance(m);
      }
    }
    if (progress) progress->Finish();
    EpochMetrics metrics;
    metrics.epoch = epoch + 1;
    metrics.train_loss = state.loss_sum / static_cast<double>(state.count);
    metrics.train_accuracy = static_cast<double>(state.correct) / static_cast<double>(state.count);
    metrics.seconds = seconds_before + std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    metrics.samples_per_s = static_cast<double>(n) / metrics.seconds;
    metrics.learning_rate = LearningRate(c, step - 1);
    if (hooks.on_epoch) hooks.on_epoch(metrics, step);
    state = EpochState{epoch + 1};
  }
}

std::string ReadJsonText(const fs::path& p) { return ReadFile(p); }

// The saved state of an interrupted run (train_state.json) when --resume finds one; throws
// when it was written with another configuration or seed.
std::optional<nlohmann::json> LoadResumeState(const TrainOptions& options, const fs::path& state_path) {
  if (options.resume && fs::exists(state_path)) {
    nlohmann::json saved_state = nlohmann::json::parse(ReadJsonText(state_path), nullptr, false);
    if (saved_state.is_discarded())
      throw InputError::At(state_path.string(), "", "a JSON training state", "unparsable text");
    NetworkConfig before = ParseConfigToml(saved_state.at("config_toml").get<std::string>(), state_path.string());
    NetworkConfig now = options.config;
    before.epochs = now.epochs;  // a resumed run may be extended
    if (ToToml(before) != ToToml(now) || saved_state.at("seed").get<std::uint64_t>() != options.seed)
      throw ConfigError(fmt::format("{}: --resume with another configuration or seed than the interrupted run "
                                    "(start a new --out folder, or resume with the same settings)",
                                    state_path.string()));
    return saved_state;
  }
  if (options.resume) LogWarn("--resume: {} has no training state; starting from scratch", options.out_dir.string());
  return std::nullopt;
}

// Frozen backbone: a TorchScript file, or the small CNN pre-trained on these training folds
// (reloaded when resuming). Sets the image side of `dims`.
std::optional<internal::Backbone> PrepareBackbone(const TrainOptions& options, const io::GraspSamples& train,
                                                  bool resuming, internal::NetDims* dims, std::int64_t* batches_run) {
  const NetworkConfig& config = options.config;
  std::optional<internal::Backbone> backbone;
  if (!UsesImages(config.kind)) return backbone;
  if (config.backbone != "small") {
    backbone = internal::LoadTorchScriptBackbone(config);
  } else if (config.backbone_training == "frozen") {
    const fs::path backbone_path = options.out_dir / "backbone.pt";
    internal::SmallCnn cnn(config.small_channels, config.image_size);
    if (resuming && fs::exists(backbone_path)) {
      torch::load(cnn, backbone_path.string());
    } else {
      // Pre-training: the hand network with a trainable small CNN, end to end, on `train` only.
      NetworkConfig pre = config;
      pre.kind = NetworkKind::kHand;
      pre.epochs = config.pretrain_epochs;
      internal::NetDims pre_dims{dims->classes, 0, 0, true};
      torch::manual_seed(options.seed ^ 0x9E3779B97F4A7C15ull);
      GraspNet pre_net(pre, pre_dims);
      auto pre_opt = MakeOptimizer(pre_net, pre);
      const auto pre_in = internal::BuildInputs(pre, train, {}, nullptr, {}, nullptr);
      LoopHooks hooks;
      hooks.order_stream = 1u << 20;
      hooks.label = "backbone pre-training";
      hooks.show_progress = options.show_progress;
      RunEpochs(pre_net, pre_opt, pre, pre.epochs, pre_in, options.seed, {}, 0, hooks, batches_run);
      cnn = pre_net->backbone;
      internal::SaveAtomic(backbone_path, [&](const std::string& p) { torch::save(cnn, p); });
    }
    backbone = internal::SmallBackbone(cnn, config);
  } else {
    dims->scratch_backbone = true;
  }
  if (backbone) dims->image_features = 2 * backbone->dims;
  return backbone;
}

struct TrainingInputs {
  Inputs train;
  std::optional<Inputs> val;  // when validation samples were given
  FeatureCacheStats cache_stats;
};

// The network inputs of the training and validation samples; frozen backbone features come
// from (and go to) the feature cache.
TrainingInputs BuildTrainingInputs(const NetworkConfig& config, const io::GraspSamples& train,
                                   const io::GraspSamples* val, const internal::InputNorm& norm,
                                   const std::optional<internal::Backbone>& backbone, const fs::path& cache) {
  FeatureCacheStats cache_stats;
  Inputs train_in = internal::BuildInputs(config, train, norm, backbone ? &*backbone : nullptr, cache, &cache_stats);
  std::optional<Inputs> val_in;
  if (val != nullptr && val->size() > 0)
    val_in = internal::BuildInputs(config, *val, norm, backbone ? &*backbone : nullptr, cache, nullptr);
  if (backbone)
    LogInfo("backbone features: {} cached, {} computed ({} dims per frame)", cache_stats.hits, cache_stats.misses,
            cache_stats.feature_dims);
  return {std::move(train_in), std::move(val_in), cache_stats};
}

// The run's files: best/last weights, the resume files train_state.json names, model.json,
// config and log. Holds the run's step, best loss and history between epochs.
class Checkpoints {
 public:
  Checkpoints(const TrainOptions& options, const io::GraspSamples& train, GraspNet& net, torch::optim::SGD& opt,
              internal::ModelMeta meta, TrainResult* result)
      : options_(options), train_(train), net_(net), opt_(opt), meta_(std::move(meta)), result_(*result),
        state_path_(options.out_dir / "train_state.json") {}

  std::int64_t step() const { return step_; }
  void set_step(std::int64_t step) { step_ = step; }

  // Continues from `saved_state`: history, best epoch, step, weights and optimiser; returns
  // where the interrupted run stopped.
  EpochState Restore(const nlohmann::json& saved_state) {
    EpochState start;
    for (const auto& m : saved_state.at("history")) result_.history.push_back(MetricsFromJson(m));
    result_.best_epoch = saved_state.at("best_epoch").get<int>();
    best_loss_ = saved_state.at("best_loss").is_null() ? best_loss_ : saved_state.at("best_loss").get<double>();
    step_ = saved_state.at("step").get<std::int64_t>();
    current_files_ = saved_state.at("resume_files").get<std::string>();
    const auto& partial = saved_state.at("partial");
    if (!partial.is_null()) {
      start.epoch = partial.at("epoch").get<int>();
      start.batch = partial.at("batch").get<std::int64_t>();
      start.loss_sum = partial.at("loss_sum").get<double>();
      start.correct = partial.at("correct").get<std::int64_t>();
      start.count = partial.at("count").get<std::int64_t>();
      start.seconds = partial.at("seconds").get<double>();
    } else {
      start.epoch = saved_state.at("epochs_done").get<int>();
    }
    const fs::path& out_dir = options_.out_dir;
    try {
      torch::load(net_, (out_dir / (current_files_ + ".pt")).string());
      torch::load(opt_, (out_dir / (current_files_ + "-optim.pt")).string());
    } catch (const c10::Error& e) {
      throw InputError::At((out_dir / (current_files_ + ".pt")).string(), "", "the checkpoint named in train_state.json",
                           std::string(e.what_without_backtrace()).substr(0, 200));
    }
    LogInfo("resuming {} at epoch {} batch {} (step {})", out_dir.string(), start.epoch + 1, start.batch, step_);
    return start;
  }

  // After a finished epoch: best/last weights and resume files (timed into `metrics`), then
  // the epoch joins the history on disk. `score`: the loss that picks the best epoch.
  void SaveEpoch(EpochMetrics* metrics, double score) {
    using Clock = std::chrono::steady_clock;
    const auto t_save = Clock::now();
    if (score < best_loss_) {
      best_loss_ = score;
      result_.best_epoch = metrics->epoch;
      internal::SaveAtomic(options_.out_dir / "best.pt", [&](const std::string& p) { torch::save(net_, p); });
    }
    internal::SaveAtomic(options_.out_dir / "last.pt", [&](const std::string& p) { torch::save(net_, p); });
    const auto files = fmt::format("resume-e{}", metrics->epoch);
    SaveResume(files);
    metrics->checkpoint_seconds = std::chrono::duration<double>(Clock::now() - t_save).count();
    result_.history.push_back(*metrics);
    WriteMeta();
    WriteState(files, nullptr, metrics->epoch);
  }

  // Mid-epoch interrupt: resume files and the partial epoch's state.
  void SaveInterrupted(const EpochState& s) {
    const auto files = fmt::format("resume-e{}-b{}", s.epoch + 1, s.batch);
    SaveResume(files);
    WriteState(files,
               {{"epoch", s.epoch}, {"batch", s.batch}, {"loss_sum", s.loss_sum}, {"correct", s.correct},
                {"count", s.count}, {"seconds", s.seconds}},
               static_cast<int>(result_.history.size()));
    // How to continue depends on the tool (handpose-train needs --resume, a cross-validation
    // fold resumes by itself), so the message names both.
    LogInfo("interrupted in epoch {} after batch {}: state saved in {} (handpose-train: rerun with --resume; "
            "handpose-crossval: rerun the same command)",
            s.epoch + 1, s.batch, options_.out_dir.string());
  }

  void WriteMeta() {
    meta_.extra["best_epoch"] = result_.best_epoch;
    meta_.extra["epochs_done"] = static_cast<int>(result_.history.size());
    meta_.extra["provenance"] = options_.provenance.ToJson();
    const fs::path& out_dir = options_.out_dir;
    WriteFileAtomic(out_dir / "model.json", internal::MetaToJson(meta_).dump(2));
    WriteFileAtomic(out_dir / "config.toml", ToToml(options_.config));
    WriteFileAtomic(out_dir / "class_names.txt", [&] {
      std::string t;
      for (const auto& n : train_.class_names) t += n + "\n";
      return t;
    }());
    WriteFileAtomic(out_dir / "log.csv", CsvLog(result_.history));
  }

 private:
  void WriteState(const std::string& files, const nlohmann::json& partial, int epochs_done) {
    nlohmann::json s;
    s["config_toml"] = ToToml(options_.config);
    s["seed"] = options_.seed;
    s["step"] = step_;
    s["epochs_done"] = epochs_done;
    s["best_epoch"] = result_.best_epoch;
    s["best_loss"] = std::isfinite(best_loss_) ? nlohmann::json(best_loss_) : nlohmann::json(nullptr);
    s["resume_files"] = files;
    s["partial"] = partial;
    s["history"] = nlohmann::json::array();
    for (const auto& m : result_.history) s["history"].push_back(ToJson(m));
    WriteFileAtomic(state_path_, s.dump(2));
    // Older resume files are removed only once the state no longer names them.
    if (!current_files_.empty() && current_files_ != files) {
      fs::remove(options_.out_dir / (current_files_ + ".pt"));
      fs::remove(options_.out_dir / (current_files_ + "-optim.pt"));
    }
    current_files_ = files;
  }
  void SaveResume(const std::string& files) {
    internal::SaveAtomic(options_.out_dir / (files + ".pt"), [&](const std::string& p) { torch::save(net_, p); });
    internal::SaveAtomic(options_.out_dir / (files + "-optim.pt"), [&](const std::string& p) { torch::save(opt_, p); });
  }

  const TrainOptions& options_;
  const io::GraspSamples& train_;
  GraspNet& net_;
  torch::optim::SGD& opt_;
  internal::ModelMeta meta_;
  TrainResult& result_;
  fs::path state_path_;
  std::int64_t step_ = 0;
  double best_loss_ = std::numeric_limits<double>::infinity();
  std::string current_files_;  // resume files named in train_state.json
};

}  // namespace

TrainResult TrainNetwork(const TrainOptions& options, const io::GraspSamples& train, const io::GraspSamples* val) {
  const NetworkConfig& config = options.config;
  ValidateConfig(config);
  CheckData(config, train, val);
  if (options.out_dir.empty()) throw UsageError("TrainNetwork: no output folder (--out)");
  fs::create_directories(options.out_dir);
  torch::set_num_threads(std::max(1, options.threads));
  const fs::path cache = options.feature_cache.empty() ? options.out_dir / "features.h5" : options.feature_cache;
  const std::optional<nlohmann::json> saved_state = LoadResumeState(options, options.out_dir / "train_state.json");
  const bool resuming = saved_state.has_value();

  std::int64_t batches_run = 0;
  internal::InputNorm norm = internal::FitNorm(config.kind, internal::SequenceChannels(config.kind, train), train);
  internal::NetDims dims;
  dims.classes = train.num_classes();
  dims.sequence = UsesSequence(config.kind) ? static_cast<std::int64_t>(norm.mean.size()) : 0;
  const std::optional<internal::Backbone> backbone = PrepareBackbone(options, train, resuming, &dims, &batches_run);
  const TrainingInputs inputs = BuildTrainingInputs(config, train, val, norm, backbone, cache);

  torch::manual_seed(options.seed);
  GraspNet net(config, dims);
  auto opt = MakeOptimizer(net, config);
  internal::ModelMeta meta;
  meta.config = config;
  meta.class_names = train.class_names;
  meta.dims = dims;
  meta.norm = norm;
  if (backbone) {
    meta.backbone_id = backbone->id;
    meta.backbone_weights_sha256 = backbone->weights_sha256;
    meta.feature_key = inputs.cache_stats.key;
  }

  TrainResult result;
  result.model_dir = options.out_dir;
  result.resumed = resuming;
  result.feature_cache = inputs.cache_stats;
  Checkpoints checkpoints(options, train, net, opt, std::move(meta), &result);
  EpochState start;
  if (resuming) start = checkpoints.Restore(*saved_state);

  const auto weights = ClassWeights(config, dims.classes);
  LoopHooks hooks;
  hooks.interrupt_after_batches = options.interrupt_after_batches;
  hooks.show_progress = options.show_progress;
  hooks.on_epoch = [&](const EpochMetrics& m_in, std::int64_t step_now) {
    checkpoints.set_step(step_now);
    EpochMetrics m = m_in;
    using Clock = std::chrono::steady_clock;
    if (inputs.val) {
      const auto t0 = Clock::now();
      const auto v = Validate(net, *inputs.val, config, *val, weights);
      m.val_loss = v.loss;
      m.val_error = v.rates.error;
      m.val_grasp_error = v.rates.grasp_error;
      m.validation_seconds = std::chrono::duration<double>(Clock::now() - t0).count();
    }
    checkpoints.SaveEpoch(&m, inputs.val ? m.val_loss : m.train_loss);
    const double eta =
        (m.seconds + (inputs.val ? m.validation_seconds : 0.0) + m.checkpoint_seconds) * (config.epochs - m.epoch);
    LogInfo("epoch {}/{}: loss {:.4f} acc {:.3f}{} | {:.0f} samples/s, ETA {:.0f} s", m.epoch, config.epochs,
            m.train_loss, m.train_accuracy,
            inputs.val ? fmt::format(" | val loss {:.4f} error {:.3f} grasp error {:.3f}", m.val_loss, m.val_error,
                                     m.val_grasp_error)
                       : std::string(),
            m.samples_per_s, eta);
    LogDebug("epoch {}: batches {:.2f} s, validation {:.2f} s, checkpoints {:.2f} s", m.epoch, m.seconds,
             inputs.val ? m.validation_seconds : 0.0, m.checkpoint_seconds);
  };
  hooks.on_interrupt = [&](const EpochState& s, std::int64_t step_now) {
    checkpoints.set_step(step_now);
    checkpoints.SaveInterrupted(s);
  };
  RunEpochs(net, opt, config, config.epochs, inputs.train, options.seed, start, checkpoints.step(), hooks, &batches_run);
  if (result.history.empty()) throw Error("no epoch was run");
  checkpoints.WriteMeta();
  return result;
}

ErrorRates ScoreLikelihoods(const Eigen::MatrixXf& like, const io::GraspSamples& s) {
  if (like.rows() != s.size() || like.cols() != s.num_classes())
    throw Error(fmt::format("ScoreLikelihoods: {}x{} likelihoods for {} frames and {} classes", like.rows(),
                            like.cols(), s.size(), s.num_classes()));
  ErrorRates r;
  std::int64_t wrong = 0, grasp_wrong = 0;
  for (Eigen::Index i = 0; i < like.rows(); ++i) {
    Eigen::Index arg = 0;
    like.row(i).maxCoeff(&arg);
    const bool bad = arg != s.label[static_cast<std::size_t>(i)];
    wrong += bad;
    if (s.label[static_cast<std::size_t>(i)] != 0) {
      ++r.grasp_frames;
      grasp_wrong += bad;
    }
  }
  r.frames = like.rows();
  if (r.frames > 0) r.error = static_cast<double>(wrong) / static_cast<double>(r.frames);
  if (r.grasp_frames > 0) r.grasp_error = static_cast<double>(grasp_wrong) / static_cast<double>(r.grasp_frames);
  return r;
}

}  // namespace handpose::prediction
