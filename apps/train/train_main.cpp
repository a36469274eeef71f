// handpose-train: trains one grasp-prediction network (thesis §6.5, §7.2) on a grasp sample
// file and writes a model folder (docs/prediction.md).
#include <set>

#include <fmt/format.h>
#include <fmt/ranges.h>

#include "handpose/cli/app.hpp"
#include "handpose/core/error.hpp"
#include "handpose/core/logging.hpp"
#include "handpose/io/grasp_samples.hpp"
#include "handpose/prediction/train.hpp"

namespace {
namespace pred = handpose::prediction;
namespace io = handpose::io;

struct Options {
  std::string data, network, out, feature_cache;
  bool resume = false;
  std::vector<std::string> val_subjects, val_objects, val_trials;
  std::int64_t interrupt_after_batches = -1;
  pred::NetworkConfig values;  // raw option values; applied only where given
  std::vector<std::pair<CLI::Option*, std::function<void(pred::NetworkConfig&)>>> setters;
};

template <typename T>
void Add(CLI::App& app, Options* o, const std::string& name, T pred::NetworkConfig::*field, const std::string& help) {
  auto* opt = app.add_option(name, o->values.*field, help);
  o->setters.emplace_back(opt, [o, field](pred::NetworkConfig& c) { c.*field = o->values.*field; });
}

void AddOptions(CLI::App& app, Options* o) {
  app.add_option("--data", o->data, "Grasp sample file (handpose.grasp_samples) or a folder holding samples.h5")
      ->required()
      ->check(handpose::cli::ExistingPath());
  app.add_option("--network", o->network, "hand | gaze | combined | vr-hand | vr-gaze | vr-combined")->required();
  app.add_option("--out", o->out, "Model folder to write")->required();
  app.add_flag("--resume", o->resume, "Continue the interrupted or finished run in --out exactly");
  app.add_option("--val-subjects", o->val_subjects, "Subject names held out for validation")->delimiter(',');
  app.add_option("--val-objects", o->val_objects, "Object names held out for validation")->delimiter(',');
  app.add_option("--val-trials", o->val_trials, "Trial names held out for validation")->delimiter(',');
  app.add_option("--feature-cache", o->feature_cache, "HDF5 cache of frozen backbone features (default OUT/features.h5)");
  app.add_option("--interrupt-after-batches", o->interrupt_after_batches)->group("");  // tests only
  using C = pred::NetworkConfig;
  Add(app, o, "--epochs", &C::epochs, "Training epochs (40)");
  Add(app, o, "--sequence-length", &C::sequence_length, "LSTM window L in frames (50; 13 for the task experiment)");
  Add(app, o, "--lstm-hidden", &C::lstm_hidden, "LSTM state size");
  Add(app, o, "--lstm-layers", &C::lstm_layers, "Stacked LSTM layers");
  Add(app, o, "--backbone", &C::backbone, "small | vgg19 | torchscript");
  Add(app, o, "--backbone-weights", &C::backbone_weights, "TorchScript backbone file (vgg19, torchscript)");
  Add(app, o, "--backbone-training", &C::backbone_training, "small backbone: scratch | frozen (pre-trained, cached)");
  Add(app, o, "--pretrain-epochs", &C::pretrain_epochs, "Epochs of small-backbone pre-training (frozen)");
  Add(app, o, "--image-size", &C::image_size, "Backbone input side in px");
  Add(app, o, "--pixel-mean-rgb", &C::pixel_mean_rgb, "Mean subtracted from R, G, B");
  Add(app, o, "--pixel-scale", &C::pixel_scale, "Factor applied after the mean");
  Add(app, o, "--channel-order", &C::channel_order, "rgb | bgr, as fed to the backbone");
  Add(app, o, "--backbone-output", &C::backbone_output, "Expected per-image backbone output shape");
  Add(app, o, "--small-channels", &C::small_channels, "Small CNN conv widths");
  Add(app, o, "--dense", &C::dense, "Hidden FC widths before the output layer");
  Add(app, o, "--learning-rate", &C::learning_rate, "SGD learning rate (hand 1e-4, gaze/VR 1e-2, combined 1e-3)");
  Add(app, o, "--lr-decay", &C::lr_decay, "Keras time decay: lr / (1 + decay * step)");
  Add(app, o, "--momentum", &C::momentum, "SGD momentum");
  Add(app, o, "--nesterov", &C::nesterov, "Nesterov momentum (true/false)");
  Add(app, o, "--batch-size", &C::batch_size, "Minibatch size");
  Add(app, o, "--idle-weight", &C::idle_weight, "Class weight of idle frames");
  Add(app, o, "--grasp-weight", &C::grasp_weight, "Class weight of grasp frames");
  Add(app, o, "--feature-batch", &C::feature_batch, "Frames per backbone forward pass");
}

// Trial -> validation when its subject, first object or name is listed.
std::vector<bool> ValidationTrials(const io::GraspSamples& s, const Options& o) {
  auto check = [](const std::vector<std::string>& wanted, const std::vector<std::string>& names, const char* what) {
    for (const auto& w : wanted)
      if (std::find(names.begin(), names.end(), w) == names.end())
        throw handpose::UsageError(fmt::format("--val-{}: unknown name '{}' (the data has: {})", what, w,
                                               fmt::join(names, ", ")));
  };
  check(o.val_subjects, s.subject_names, "subjects");
  check(o.val_objects, s.object_names, "objects");
  check(o.val_trials, s.trial_names, "trials");
  auto listed = [](const std::vector<std::string>& v, const std::string& x) {
    return std::find(v.begin(), v.end(), x) != v.end();
  };
  std::vector<bool> val(s.trial_names.size(), false);
  for (const auto& span : io::TrialSpans(s)) {
    const auto r = static_cast<std::size_t>(span.begin);
    val[static_cast<std::size_t>(span.trial)] =
        listed(o.val_subjects, s.subject_names[static_cast<std::size_t>(s.subject[r])]) ||
        listed(o.val_objects, s.object_names[static_cast<std::size_t>(s.object[r])]) ||
        listed(o.val_trials, s.trial_names[static_cast<std::size_t>(span.trial)]);
  }
  return val;
}

void Run(Options& o, handpose::cli::RunContext& ctx) {
  pred::TrainOptions t;
  t.config = pred::DefaultConfig(pred::ParseNetworkKind(o.network));
  for (const auto& [opt, set] : o.setters)
    if (opt->get_name() == "--backbone" && opt->count() > 0) set(t.config);
  pred::ApplyBackbonePreset(t.config);
  for (const auto& [opt, set] : o.setters)
    if (opt->count() > 0) set(t.config);
  pred::ValidateConfig(t.config);
  t.seed = ctx.common().seed;
  t.threads = ctx.common().threads;
  t.out_dir = o.out;
  t.resume = o.resume;
  t.feature_cache = o.feature_cache;
  t.show_progress = !ctx.common().quiet;
  t.interrupt_after_batches = o.interrupt_after_batches;
  t.provenance = ctx.MakeProvenance();
  const auto path = io::ResolveGraspSamplesPath(o.data);
  t.provenance.AddInput(path);
  if (!t.config.backbone_weights.empty() && pred::UsesImages(t.config.kind))
    t.provenance.AddInput(t.config.backbone_weights);

  const auto all = io::ReadGraspSamples(path, {.images = pred::UsesImages(t.config.kind)});
  std::vector<bool> val_trials = ValidationTrials(all, o);
  std::vector<bool> train_trials(val_trials.size());
  for (std::size_t i = 0; i < val_trials.size(); ++i) train_trials[i] = !val_trials[i];
  const bool has_val = std::find(val_trials.begin(), val_trials.end(), true) != val_trials.end();
  const auto train = has_val ? io::SelectTrials(all, train_trials) : all;
  std::optional<io::GraspSamples> val;
  if (has_val) val = io::SelectTrials(all, val_trials);
  handpose::LogInfo("{}: {} training frames, {} validation frames, {} classes", path.string(), train.size(),
                    val ? val->size() : 0, all.num_classes());

  const auto result = pred::TrainNetwork(t, train, val ? &*val : nullptr);
  const auto& last = result.history.back();
  auto& sum = ctx.summary();
  sum["network"] = o.network;
  sum["epochs"] = last.epoch;
  sum["best_epoch"] = result.best_epoch;
  sum["resumed"] = result.resumed;
  sum["train_loss"] = last.train_loss;
  sum["train_accuracy"] = last.train_accuracy;
  if (val) {
    sum["val_error"] = last.val_error;
    sum["val_grasp_error"] = last.val_grasp_error;
  }
  sum["samples_per_s"] = last.samples_per_s;
  ctx.AddOutput("model", o.out);
}

}  // namespace

int main(int argc, char** argv) {
  static Options opts;
  handpose::cli::CommandSpec spec{
      "handpose-train", "Train a grasp-prediction network.",
      "Trains the hand image, gaze, combined or VR network (thesis 6.5, 7.2) on a grasp sample file with SGD "
      "(Nesterov 0.9, time decay), class weights 0.2 idle / 1 grasps, and writes best/last checkpoints, "
      "config.toml, model.json and log.csv to --out after every epoch. Ctrl-C saves; --resume continues exactly.",
      "handpose-train --data samples.h5 --network gaze --config configs/train/gaze.toml --val-subjects s5 --out model/",
      [](CLI::App& app) { AddOptions(app, &opts); },
      [](handpose::cli::RunContext& ctx) {
        handpose::cli::CheckOutputFolder(opts.out);
        Run(opts, ctx);
      }};
  return handpose::cli::AppMain(argc, argv, spec);
}
