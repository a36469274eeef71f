#include "grasp_command.hpp"

#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <cerrno>
#include <fstream>
#include <map>
#include <set>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "grasp_report_options.hpp"
#include "handpose/core/atomic_file.hpp"
#include "handpose/core/error.hpp"
#include "handpose/core/logging.hpp"
#include "handpose/core/progress.hpp"
#include "handpose/eval/centroid_baseline.hpp"
#include "handpose/eval/class_grouping.hpp"
#include "handpose/eval/fold_output.hpp"
#include "handpose/eval/grasp_report.hpp"
#include "handpose/eval/metrics.hpp"
#include "handpose/eval/splits.hpp"
#include "handpose/eval/subsample.hpp"
#include "handpose/io/grasp_samples.hpp"
#ifdef HANDPOSE_CROSSVAL_WITH_PREDICTION
#include "handpose/prediction/config.hpp"
#include "handpose/prediction/train.hpp"
#endif

namespace handpose::crossval {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

struct GraspConfig {
  std::vector<std::string> data;
  std::string split, report, folds_file, groups_file, title, thesis_table, fold, checkpoint = "last";
  std::string train_configs = "configs/train", config_suffix, cocluster_network = "hand";
  std::vector<std::string> networks = {"hand", "gaze", "combined"};
  int k = 5, epochs = 0, jobs = 1, cocluster_groups = 0, min_class_frames = 0, sequence_length = 0;
  int min_class_groups = 0;
  int steps = 50, area_class = 1, centroid_window = 10, frame_stride = 1;
  double before_touch_ms = 625;
  bool area_to_touch = false, no_figures = false;
};

const std::set<std::string> kTorchNetworks = {"hand", "gaze", "combined", "vr-hand", "vr-gaze", "vr-combined"};
bool NeedsImages(const std::string& n) { return n == "hand" || n == "combined"; }

std::string GroupKind(eval::SplitKind kind) {
  switch (kind) {
    case eval::SplitKind::kObject: return "Object";
    case eval::SplitKind::kSubject: return "Subject";
    case eval::SplitKind::kTrial: return "Trial";
    case eval::SplitKind::kKFold: return "Fold";
  }
  return "Fold";
}

std::string SafeName(const std::string& s) {
  std::string o;
  for (char c : s) o += (std::isalnum(static_cast<unsigned char>(c)) || c == '-' || c == '_') ? c : '_';
  return o;
}

fs::path FoldDir(const fs::path& report, const eval::FoldPlan& plan, std::size_t k) {
  return report / "folds" / fmt::format("fold-{:02d}-{}", k, SafeName(plan.folds[k].name));
}

// --fold: "" (all folds), an index, or "env" ($SLURM_ARRAY_TASK_ID, else $HANDPOSE_FOLD).
int SelectedFold(const std::string& fold, std::size_t num_folds) {
  if (fold.empty()) return -1;
  std::string value = fold, source = "--fold";
  if (fold == "env") {
    for (const char* var : {"SLURM_ARRAY_TASK_ID", "HANDPOSE_FOLD"})
      if (const char* v = std::getenv(var)) {
        value = v;
        source = std::string("$") + var;
        break;
      }
    if (value == "env") throw UsageError("--fold env: neither $SLURM_ARRAY_TASK_ID nor $HANDPOSE_FOLD is set");
  }
  std::size_t used = 0;
  int k = -1;
  try {
    k = std::stoi(value, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used != value.size() || k < 0 || static_cast<std::size_t>(k) >= num_folds)
    throw UsageError(fmt::format("{} = '{}': expected a fold index 0..{}", source, value, num_folds - 1));
  return k;
}

#ifdef HANDPOSE_CROSSVAL_WITH_PREDICTION
prediction::NetworkConfig NetworkConfigFor(const GraspConfig& cfg, const std::string& network) {
  const fs::path file = fs::path(cfg.train_configs) / (network + cfg.config_suffix + ".toml");
  prediction::NetworkConfig config = !cfg.train_configs.empty() && fs::is_regular_file(file)
                                         ? prediction::LoadConfigFile(file)
                                         : prediction::DefaultConfig(prediction::ParseNetworkKind(network));
  if (config.kind != prediction::ParseNetworkKind(network))
    throw ConfigError(fmt::format("{}: network '{}', expected '{}'", file.string(), prediction::NetworkName(config.kind), network));
  if (cfg.epochs > 0) config.epochs = cfg.epochs;
  if (cfg.sequence_length > 0) {
    config.sequence_length = cfg.sequence_length;
  } else if (cfg.frame_stride > 1) {
    // L is in frames: keep the window's duration at fps / stride.
    config.sequence_length = std::max(2, static_cast<int>(std::lround(static_cast<double>(config.sequence_length) / cfg.frame_stride)));
  }
  prediction::ValidateConfig(config);
  return config;
}
#endif

Eigen::MatrixXf TrainAndPredict(const GraspConfig& cfg, const cli::RunContext& ctx, const std::string& network,
                                const io::GraspSamples& train, const io::GraspSamples& test, const fs::path& fold_dir, json* info) {
  if (network == "centroid") {
    const eval::CentroidModel m = eval::FitCentroid(train, cfg.centroid_window);
    (*info)["window"] = cfg.centroid_window;
    return eval::PredictCentroid(m, test);
  }
#ifdef HANDPOSE_CROSSVAL_WITH_PREDICTION
  prediction::TrainOptions opts;
  opts.config = NetworkConfigFor(cfg, network);
  opts.seed = ctx.common().seed;
  opts.threads = ctx.common().threads;
  opts.out_dir = fold_dir / "models" / network;
  opts.resume = fs::exists(opts.out_dir / "train_state.json");  // an interrupted fold continues
  opts.provenance = ctx.MakeProvenance();
  opts.show_progress = !ctx.common().quiet;
  const prediction::TrainResult tr = prediction::TrainNetwork(opts, train, nullptr);
  (*info)["epochs"] = opts.config.epochs;
  (*info)["best_epoch"] = tr.best_epoch;
  (*info)["resumed"] = tr.resumed;
  (*info)["config_toml"] = prediction::ToToml(opts.config);
  if (!tr.history.empty()) {
    (*info)["final_train_loss"] = tr.history.back().train_loss;
    (*info)["final_train_accuracy"] = tr.history.back().train_accuracy;
  }
  const prediction::TrainedModel model = prediction::LoadTrainedModel(opts.out_dir, cfg.checkpoint);
  prediction::PredictOptions predict;
  predict.threads = ctx.common().threads;
  return prediction::Predict(model, test, predict);
#else
  (void)ctx;
  (void)train;
  (void)test;
  (void)fold_dir;
  throw UsageError(fmt::format("network '{}' needs libtorch, and this build has HANDPOSE_WITH_TORCH=OFF (use --networks centroid)", network));
#endif
}

void RunFold(const GraspConfig& cfg, const cli::RunContext& ctx, const io::GraspSamples& samples, const eval::FoldPlan& plan,
             std::size_t k, const fs::path& report_dir, const eval::GraspReportOptions& report_options) {
  const fs::path dir = FoldDir(report_dir, plan, k);
  const eval::Fold& fold = plan.folds[k];
  if (eval::FoldComplete(dir)) {
    LogInfo("fold {} ({}): finished before, skipped ({})", k, fold.name, dir.string());
    return;
  }
  LogInfo("fold {} ({}): {} test trials, {} training trials", k, fold.name, fold.test_trials.size(), fold.train_trials.size());
  const io::GraspSamples train = io::SelectTrials(samples, eval::TrialMask(samples, fold.train_trials));
  eval::FoldOutput out;
  out.name = fold.name;
  out.index = static_cast<int>(k);
  out.test = io::SelectTrials(samples, eval::TrialMask(samples, fold.test_trials));
  out.networks = cfg.networks;
  out.info = {{"split", eval::SplitName(plan.kind)}, {"report", ReportOptionsToJson(report_options)}, {"networks", json::object()},
              {"train_frames", train.size()}, {"test_frames", out.test.size()}};
  for (const auto& network : cfg.networks) {
    ThrowIfInterrupted();
    json info = json::object();
    const auto t0 = std::chrono::steady_clock::now();
    out.likelihoods.push_back(TrainAndPredict(cfg, ctx, network, train, out.test, dir, &info));
    info["seconds"] = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const eval::ErrorRates e = eval::ComputeErrors(out.test.label, eval::Argmax(out.likelihoods.back()));
    LogInfo("fold {} ({}) {}: error {:.3f}, grasp error {:.3f} ({:.1f} s)", k, fold.name, network, e.error, e.grasp_error,
            info["seconds"].get<double>());
    out.info["networks"][network] = info;
  }
  out.test.provenance = ctx.MakeProvenance();
  eval::WriteFoldOutput(dir, out);
}

// Our own argv (Linux): the child processes rerun this command line with one fold each.
std::vector<std::string> OwnArgv() {
  std::ifstream f("/proc/self/cmdline", std::ios::binary);
  std::vector<std::string> args;
  std::string a;
  while (std::getline(f, a, '\0')) args.push_back(a);
  if (args.empty()) throw Error("cannot read /proc/self/cmdline to start fold processes");
  return args;
}

std::vector<std::string> ChildArgs(const std::vector<std::string>& argv, const std::vector<std::pair<std::string, std::string>>& set) {
  static const std::set<std::string> with_value = {"--fold", "--jobs", "--threads", "--report", "--cocluster-groups", "--groups", "--folds-file"};
  static const std::set<std::string> flags = {"--json", "--quiet"};
  std::set<std::string> replaced;
  for (const auto& kv : set) replaced.insert(kv.first);
  std::vector<std::string> out = {argv[0]};
  for (std::size_t i = 1; i < argv.size(); ++i) {
    const std::string& a = argv[i];
    const std::string key = a.substr(0, a.find('='));
    if (flags.count(a)) continue;
    if (with_value.count(key)) {
      if (key == a) ++i;  // "--fold 3": skip the value too
      continue;
    }
    if (key == "--networks" && replaced.count(key)) {  // "--networks a,b" or "--networks a b"
      if (key == a)
        while (i + 1 < argv.size() && argv[i + 1].rfind("--", 0) != 0) ++i;
      continue;
    }
    out.push_back(a);
  }
  for (const auto& [k, v] : set) {
    out.push_back(k);
    if (!v.empty()) out.push_back(v);
  }
  return out;
}

// Runs the missing folds as child processes, at most `jobs` at a time.
void RunFoldProcesses(const std::vector<std::size_t>& folds, int jobs, int threads_each, const fs::path& report_dir,
                      const fs::path& plan_file, const std::vector<std::pair<std::string, std::string>>& extra) {
  const std::string exe = fs::read_symlink("/proc/self/exe").string();
  const std::vector<std::string> argv = OwnArgv();
  std::map<pid_t, std::size_t> running;
  std::size_t next = 0;
  std::string failure;
  Progress progress("folds", static_cast<std::int64_t>(folds.size()), "folds");
  while (next < folds.size() || !running.empty()) {
    while (failure.empty() && next < folds.size() && static_cast<int>(running.size()) < jobs) {
      std::vector<std::pair<std::string, std::string>> set = {{"--fold", std::to_string(folds[next])},
                                                              {"--jobs", "1"},
                                                              {"--threads", std::to_string(threads_each)},
                                                              {"--report", report_dir.string()},
                                                              {"--folds-file", plan_file.string()},
                                                              {"--quiet", ""}};
      set.insert(set.end(), extra.begin(), extra.end());
      const std::vector<std::string> args = ChildArgs(argv, set);
      std::vector<char*> cargs;
      for (const auto& a : args) cargs.push_back(const_cast<char*>(a.c_str()));
      cargs.push_back(nullptr);
      const pid_t pid = ::fork();
      if (pid < 0) throw Error("fork failed while starting fold processes");
      if (pid == 0) {
        ::execv(exe.c_str(), cargs.data());
        ::_exit(127);
      }
      LogInfo("fold {}: process {} ({} threads)", folds[next], pid, threads_each);
      running[pid] = folds[next++];
    }
    if (running.empty()) break;
    int status = 0;
    const pid_t pid = ::waitpid(-1, &status, 0);
    if (pid < 0) {
      if (errno == EINTR) continue;
      throw Error("waitpid failed while waiting for fold processes");
    }
    const auto it = running.find(pid);
    if (it == running.end()) continue;
    const std::size_t fold = it->second;
    running.erase(it);
    const int code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
    if (code != 0 && failure.empty())
      failure = code == 130 ? "interrupted" : fmt::format("fold {} (process {}) failed with exit code {}; its messages are above", fold, pid, code);
    progress.Advance();
  }
  progress.Finish();
  if (failure == "interrupted") throw Interrupted();
  if (!failure.empty()) throw Error(failure);
}

std::vector<eval::FoldOutput> RunAllFolds(const GraspConfig& cfg, cli::RunContext& ctx, const io::GraspSamples& samples,
                                          const eval::FoldPlan& plan, const fs::path& report_dir, const fs::path& plan_file,
                                          const eval::GraspReportOptions& report_options,
                                          const std::vector<std::pair<std::string, std::string>>& child_extra) {
  std::vector<std::size_t> missing;
  for (std::size_t k = 0; k < plan.folds.size(); ++k)
    if (!eval::FoldComplete(FoldDir(report_dir, plan, k))) missing.push_back(k);
  if (missing.size() < plan.folds.size())
    LogInfo("{} of {} folds finished before; running {}", plan.folds.size() - missing.size(), plan.folds.size(), missing.size());
  if (cfg.jobs > 1 && missing.size() > 1) {
    const int jobs = std::min<int>(cfg.jobs, static_cast<int>(missing.size()));
    RunFoldProcesses(missing, jobs, std::max(1, ctx.common().threads / jobs), report_dir, plan_file, child_extra);
  } else {
    for (const std::size_t k : missing) RunFold(cfg, ctx, samples, plan, k, report_dir, report_options);
  }
  std::vector<eval::FoldOutput> outputs;
  for (std::size_t k = 0; k < plan.folds.size(); ++k) outputs.push_back(eval::ReadFoldOutput(FoldDir(report_dir, plan, k)));
  return outputs;
}

void Run(const GraspConfig& cfg, cli::RunContext& ctx) {
  const eval::SplitKind kind = eval::ParseSplitKind(cfg.split);
  if (cfg.networks.empty()) throw UsageError("--networks: at least one network");
  bool images = false;
  for (const auto& n : cfg.networks) {
    if (n != "centroid" && !kTorchNetworks.count(n))
      throw UsageError(fmt::format("unknown network '{}' (expected hand, gaze, combined, vr-hand, vr-gaze, vr-combined or centroid)", n));
#ifndef HANDPOSE_CROSSVAL_WITH_PREDICTION
    if (n != "centroid")
      throw UsageError(fmt::format("network '{}' needs libtorch, and this build has HANDPOSE_WITH_TORCH=OFF (use --networks centroid)", n));
#endif
    images = images || NeedsImages(n);
  }
  if (cfg.checkpoint != "last" && cfg.checkpoint != "best") throw UsageError("--checkpoint: expected last or best, got '" + cfg.checkpoint + "'");
  if (cfg.jobs < 1) throw UsageError("--jobs: expected >= 1");
  if (cfg.cocluster_groups > 0 && !cfg.groups_file.empty()) throw UsageError("--cocluster-groups and --groups exclude each other");
  if (cfg.cocluster_groups > 0 && !cfg.fold.empty())
    throw UsageError("--cocluster-groups needs every fold of the first pass; run without --fold, or pass --groups FILE from a finished grouping");

  const fs::path report_dir = cfg.report;
  std::vector<io::GraspSamples> parts;
  std::vector<fs::path> data_files;
  for (const auto& d : cfg.data) {
    parts.push_back(io::ReadGraspSamples(d, {.images = images}));
    data_files.push_back(io::ResolveGraspSamplesPath(d));
    ctx.summary()["data"].push_back(data_files.back().string());
  }
  io::GraspSamples samples = eval::ConcatenateSamples(parts);
  parts.clear();
  if (cfg.min_class_frames > 0) {
    std::vector<std::string> dropped;
    samples = eval::DropRareClasses(samples, cfg.min_class_frames, &dropped);
    LogInfo("dropped {} grasp classes with < {} frames; {} remain", dropped.size(), cfg.min_class_frames, samples.num_classes() - 1);
    ctx.summary()["dropped_classes"] = dropped;
  }
  if (cfg.min_class_groups > 0) {
    std::vector<std::string> dropped;
    const std::vector<std::int32_t>& group = kind == eval::SplitKind::kSubject ? samples.subject
                                             : kind == eval::SplitKind::kObject  ? samples.object
                                                                                 : samples.trial;
    samples = eval::DropClassesOfFewGroups(samples, group, cfg.min_class_groups, &dropped);
    LogInfo("dropped {} grasp classes seen in < {} {} groups; {} remain", dropped.size(), cfg.min_class_groups, eval::SplitName(kind),
            samples.num_classes() - 1);
    ctx.summary()["dropped_classes_few_groups"] = dropped;
  }
  if (cfg.frame_stride > 1) {
    const std::int64_t before = samples.size();
    samples = eval::SubsampleFrames(samples, cfg.frame_stride);
    LogInfo("--frame-stride {}: {} of {} frames kept", cfg.frame_stride, samples.size(), before);
  }

  eval::FoldPlan plan;
  if (!cfg.folds_file.empty()) {
    plan = eval::ReadFoldPlan(cfg.folds_file);
    if (plan.kind != kind)
      throw UsageError(fmt::format("--folds-file {} is a {} split, but --split is {}", cfg.folds_file, eval::SplitName(plan.kind), cfg.split));
    eval::CheckFoldPlan(plan, samples, cfg.folds_file);
  } else {
    plan = eval::MakeFolds(samples, {.kind = kind, .k = cfg.k, .seed = ctx.common().seed});
  }
  const int selected = SelectedFold(cfg.fold, plan.folds.size());
  const fs::path plan_file = report_dir / "folds.json";
  if (selected < 0 || !fs::exists(plan_file)) eval::WriteFoldPlan(plan_file, plan);

  eval::GraspReportOptions ro;
  ro.title = cfg.title.empty() ? fmt::format("Grasp prediction, leave-one-{}-out", eval::SplitName(kind)) : cfg.title;
  if (kind == eval::SplitKind::kKFold && cfg.title.empty()) ro.title = fmt::format("Grasp prediction, {}-fold cross-validation", plan.folds.size());
  ro.thesis_table = cfg.thesis_table;
  ro.group_kind = GroupKind(kind);
  ro.steps = cfg.steps;
  ro.before_touch_s = cfg.before_touch_ms / 1000.0;
  ro.area_class = cfg.area_class;
  ro.area_to_touch = cfg.area_to_touch;
  ro.figures = !cfg.no_figures;
  ro.config_toml = ctx.config_toml();
  if (cfg.frame_stride > 1)
    ro.extra["frame_stride"] = {{"stride", cfg.frame_stride},
                                {"note", "every stride-th video frame of each trial (fps / stride); LSTM windows L / stride frames"}};
  Provenance prov = ctx.MakeProvenance();
  for (const auto& f : data_files) prov.AddInput(f);
  ro.provenance = prov.ToJson();

  // Task experiment: first pass on the fine classes, co-cluster its confusion matrix, rerun on groups.
  std::vector<std::pair<std::string, std::string>> child_extra;
  if (!cfg.groups_file.empty()) {
    samples = eval::ApplyGrouping(samples, eval::ReadGrouping(cfg.groups_file));
    child_extra.push_back({"--groups", cfg.groups_file});
  } else if (cfg.cocluster_groups > 0) {
    const auto it = std::find(cfg.networks.begin(), cfg.networks.end(), cfg.cocluster_network);
    if (it == cfg.networks.end()) throw UsageError(fmt::format("--cocluster-network '{}' is not among --networks", cfg.cocluster_network));
    const fs::path stage1 = report_dir / "stage1";
    eval::WriteFoldPlan(stage1 / "folds.json", plan);
    eval::GraspReportOptions ro1 = ro;
    ro1.title = ro.title + " — first pass on all common grasps";
    ro1.thesis_table.clear();
    // Only the network whose confusion is co-clustered runs on the fine classes.
    GraspConfig cfg1 = cfg;
    cfg1.networks = {cfg.cocluster_network};
    const std::vector<eval::FoldOutput> first =
        RunAllFolds(cfg1, ctx, samples, plan, stage1, stage1 / "folds.json", ro1, {{"--cocluster-groups", "0"}, {"--networks", cfg.cocluster_network}});
    const json r1 = eval::WriteGraspReport(first, ro1, stage1 / "report");
    // Co-clustered: confusion among the grasps on grasp frames (GraspConfusionCounts), so a
    // network that often answers idle still says which grasps look alike.
    Eigen::MatrixXd counts = Eigen::MatrixXd::Zero(samples.num_classes(), samples.num_classes());
    for (const auto& f : first) {
      const auto at = std::find(f.networks.begin(), f.networks.end(), cfg.cocluster_network);
      if (at == f.networks.end()) throw Error(fmt::format("stage 1 fold {}: no '{}' predictions (delete {} to recompute)", f.name, cfg.cocluster_network, stage1.string()));
      counts.bottomRightCorner(samples.num_classes() - 1, samples.num_classes() - 1) +=
          eval::GraspConfusionCounts(f.test.label, f.likelihoods[static_cast<std::size_t>(at - f.networks.begin())]);
    }
    // Fewer grasp classes left than groups asked for (small scales, dropped classes): one group per class at most.
    const int k = std::min(cfg.cocluster_groups, samples.num_classes() - 1);
    if (k < cfg.cocluster_groups)
      LogWarn("co-clustering: {} groups asked for, but only {} grasp classes remain; using {} groups", cfg.cocluster_groups,
              samples.num_classes() - 1, k);
    const eval::ClassGrouping grouping = eval::GroupClassesByConfusion(counts, samples.class_names, k, ctx.common().seed);
    if (static_cast<int>(grouping.members.size()) < k)
      LogWarn("co-clustering: {} groups asked for, {} found (k-means left a cluster of columns only)", k, grouping.members.size());
    eval::WriteGrouping(report_dir / "grouping.json", grouping);
    json g = json::array();
    for (std::size_t i = 0; i < grouping.members.size(); ++i) g.push_back({{"name", grouping.group_names[i]}, {"members", grouping.members[i]}});
    ro.extra["cocluster_grouping"] = {{"network", cfg.cocluster_network}, {"k", k}, {"k_requested", cfg.cocluster_groups},
                                      {"k_found", grouping.members.size()}, {"groups", g},
                                      {"confusion", "grasp frames, most likely grasp class (idle ignored)"},
                                      {"first_pass_mean_error", r1["results"][cfg.cocluster_network]["mean_error"]},
                                      {"first_pass_mean_grasp_error", r1["results"][cfg.cocluster_network]["mean_grasp_error"]},
                                      {"first_pass_classes", samples.num_classes()}};
    if (ctx.summary().contains("dropped_classes")) ro.extra["dropped_classes"] = ctx.summary()["dropped_classes"];
    if (ctx.summary().contains("dropped_classes_few_groups"))
      ro.extra["dropped_classes_few_groups"] = ctx.summary()["dropped_classes_few_groups"];
    samples = eval::ApplyGrouping(samples, grouping);
    child_extra = {{"--groups", (report_dir / "grouping.json").string()}};
    LogInfo("co-clustering: {} grasp classes -> {} groups (report_dir/grouping.json)", counts.rows() - 1, grouping.members.size());
  }
  child_extra.push_back({"--cocluster-groups", "0"});

  if (selected >= 0) {
    RunFold(cfg, ctx, samples, plan, static_cast<std::size_t>(selected), report_dir, ro);
    ctx.summary()["fold"] = selected;
    ctx.summary()["fold_name"] = plan.folds[static_cast<std::size_t>(selected)].name;
    ctx.AddOutput("fold", FoldDir(report_dir, plan, static_cast<std::size_t>(selected)).string());
    return;
  }
  const std::vector<eval::FoldOutput> outputs = RunAllFolds(cfg, ctx, samples, plan, report_dir, plan_file, ro, child_extra);
  const json r = eval::WriteGraspReport(outputs, ro, report_dir);
  ctx.summary()["folds"] = plan.folds.size();
  ctx.summary()["chance_error"] = r["chance_error"];
  for (const auto& n : cfg.networks)
    ctx.summary()["mean_error"][n] = r["results"][n]["mean_error"], ctx.summary()["mean_grasp_error"][n] = r["results"][n]["mean_grasp_error"];
  ctx.AddOutput("report", (report_dir / "report.md").string());
  ctx.AddOutput("results", (report_dir / "results.json").string());
}

}  // namespace

cli::CommandSpec GraspCommand() {
  static GraspConfig cfg;
  cli::CommandSpec spec;
  spec.name = "grasp";
  spec.summary = "Cross-validated grasp prediction (thesis Tables 6.2-6.5, 7.2; Figs. 6.15-6.18, 8.3).";
  spec.description =
      "Splits the samples by whole trials (leave one object / subject / trial out, or k folds), trains every "
      "network of --networks on each fold's training trials and predicts its test trials. Each fold writes "
      "REPORT/folds/fold-NN-NAME/ with a DONE marker; finished folds are skipped on a rerun. --fold K (or "
      "--fold env: $SLURM_ARRAY_TASK_ID) runs one fold only; --jobs N runs folds as N child processes with "
      "--threads split between them. Without --fold the report is written to REPORT/. Task experiment: "
      "--min-class-frames 75 --cocluster-groups 4 (thesis §6.8.2). Network 'centroid' is a non-neural "
      "nearest-centroid baseline that needs no libtorch.";
  spec.example = "handpose-crossval grasp --data datasets/generated/bottles/samples.h5 --split object --networks hand,gaze,combined --epochs 40 --report reports/table-6.2 --thesis-table 6.2";
  spec.add_options = [](CLI::App& app) {
    app.add_option("--data", cfg.data, "handpose.grasp_samples file(s), or folders holding samples.h5 (several: concatenated)")
        ->required()
        ->delimiter(',')->check(cli::ExistingPath());
    app.add_option("--split", cfg.split, "object | subject | trial | kfold")->required();
    app.add_option("--k", cfg.k, "Number of folds for --split kfold")->capture_default_str();
    app.add_option("--folds-file", cfg.folds_file, "Fold plan (handpose.folds JSON) to use instead of making one");
    app.add_option("--networks", cfg.networks, "Comma list: hand, gaze, combined, vr-hand, vr-gaze, vr-combined, centroid")
        ->delimiter(',')
        ->capture_default_str();
    app.add_option("--epochs", cfg.epochs, "Training epochs (0 = the network config's, 40 in the thesis)")->capture_default_str();
    app.add_option("--sequence-length", cfg.sequence_length, "LSTM window L (0 = the network config's)")->capture_default_str();
    app.add_option("--frame-stride", cfg.frame_stride, "Use every K-th video frame of each trial (fps / K; config L scaled by 1/K)")->capture_default_str();
    app.add_option("--train-configs", cfg.train_configs, "Folder of <network><suffix>.toml training configs (missing: defaults)")->capture_default_str();
    app.add_option("--config-suffix", cfg.config_suffix, "Suffix of the training config names, e.g. -task");
    app.add_option("--checkpoint", cfg.checkpoint, "Evaluate the last or best (lowest training loss) checkpoint")->capture_default_str();
    app.add_option("--fold", cfg.fold, "Run only fold K (0-based), or 'env' for $SLURM_ARRAY_TASK_ID / $HANDPOSE_FOLD");
    app.add_option("--jobs", cfg.jobs, "Folds run in parallel as child processes")->capture_default_str();
    app.add_option("--report", cfg.report, "Output folder (fold folders, tables, figures, report.md)")->required();
    app.add_option("--title", cfg.title, "Report title");
    app.add_option("--thesis-table", cfg.thesis_table, "Thesis table to compare with: 6.2, 6.3, 6.4, 6.5, 7.2");
    app.add_option("--min-class-frames", cfg.min_class_frames, "Drop grasp classes with fewer frames (task experiment: 75)")->capture_default_str();
    app.add_option("--min-class-groups", cfg.min_class_groups, "Drop grasp classes seen in fewer held-out groups (subjects, objects, trials)")->capture_default_str();
    app.add_option("--cocluster-groups", cfg.cocluster_groups, "Group the grasps into N groups by co-clustering a first pass's confusion matrix (task experiment: 4)")->capture_default_str();
    app.add_option("--cocluster-network", cfg.cocluster_network, "Network whose first-pass confusion matrix is co-clustered")->capture_default_str();
    app.add_option("--groups", cfg.groups_file, "Class grouping (handpose.class_grouping JSON) to apply");
    app.add_option("--steps", cfg.steps, "Normalised time steps per grasp (Figs. 6.16, 6.17)")->capture_default_str();
    app.add_option("--before-touch-ms", cfg.before_touch_ms, "Window before the touching point (Fig. 6.18)")->capture_default_str();
    app.add_option("--area-class", cfg.area_class, "Grasp class of the likelihood area plots (0 = every grasp class)")->capture_default_str();
    app.add_flag("--area-to-touch", cfg.area_to_touch, "Normalise area plots from grasp begin to the touching point (Fig. 8.3)");
    app.add_flag("--no-figures", cfg.no_figures, "Tables and results.json only (no gnuplot needed)");
    app.add_option("--centroid-window", cfg.centroid_window, "Window (frames) of the centroid baseline's gaze mean")->capture_default_str();
  };
  spec.run = [](cli::RunContext& ctx) { cli::CheckOutputFolder(cfg.report); Run(cfg, ctx); };
  return spec;
}

}  // namespace handpose::crossval
