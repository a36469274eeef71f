#include "handpose/experiment/grasp.hpp"

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <set>

#include <fmt/format.h>

#include "handpose/core/atomic_file.hpp"
#include "handpose/core/error.hpp"
#include "handpose/core/threads.hpp"
#include "handpose/core/logging.hpp"
#include "handpose/core/progress.hpp"
#include "handpose/eval/class_grouping.hpp"
#include "handpose/eval/fold_output.hpp"
#include "handpose/eval/metrics.hpp"
#include "handpose/eval/splits.hpp"
#include "handpose/eval/subsample.hpp"
#include "handpose/experiment/merge.hpp"
#include "handpose/experiment/predictors.hpp"
#include "handpose/io/grasp_samples.hpp"
#include "grasp_internal.hpp"

namespace handpose::experiment {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

// Set by RunFoldProcesses in its children's environment (see there).
constexpr const char* kChildEnv = "HANDPOSE_CROSSVAL_CHILD";

std::string GroupKind(eval::SplitKind kind) {
  switch (kind) {
    case eval::SplitKind::kObject: return "Object";
    case eval::SplitKind::kSubject: return "Subject";
    case eval::SplitKind::kTrial: return "Trial";
    case eval::SplitKind::kKFold: return "Fold";
  }
  return "Fold";
}

PredictorSettings SettingsOf(const GraspOptions& o) {
  PredictorSettings s;
  s.train_configs = o.train_configs;
  s.config_suffix = o.config_suffix;
  s.epochs = o.epochs;
  s.sequence_length = o.sequence_length;
  s.frame_stride = o.frame_stride;
  s.checkpoint = o.checkpoint;
  s.centroid_window = o.centroid_window;
  s.seed = o.seed;
  s.threads = o.threads;
  s.show_progress = o.show_progress;
  s.interrupt_after_batches = o.interrupt_after_batches;
  return s;
}

Provenance BaseProvenance(const GraspOptions& o) {
  Provenance p;
  p.tool = o.tool;
  p.command_line = o.command_line;
  p.config_toml = RunConfigToml(o.config_toml, "grasp");
  p.seed = o.seed;
  p.created_utc = UtcNowIso8601();
  return p;
}

// The command of one fold, as a Slurm array task or a child process runs it.
std::vector<std::string> FoldArgv(const GraspOptions& o, const std::vector<std::pair<std::string, std::string>>& set) {
  if (o.argv.empty()) return {};
  return EditArgv(o.argv, PerProcessOptions(), PerProcessFlags(), set);
}

// Seconds spent on a network's training in earlier, interrupted attempts of a fold.
double EarlierSeconds(const fs::path& dir, const std::string& network) {
  const fs::path file = dir / "elapsed.json";
  if (!fs::exists(file)) return 0;
  try {
    return json::parse(ReadFile(file)).value(network, 0.0);
  } catch (const json::exception&) {
    return 0;
  }
}

void SaveEarlierSeconds(const fs::path& dir, const std::string& network, double seconds) {
  const fs::path file = dir / "elapsed.json";
  json j = json::object();
  if (fs::exists(file)) {
    try {
      j = json::parse(ReadFile(file));
    } catch (const json::exception&) {
    }
  }
  j[network] = seconds;
  WriteFileAtomic(file, j.dump(2) + "\n");
}

}  // namespace

namespace internal {

json ReportOptionsToJson(const eval::GraspReportOptions& o) {
  return {{"title", o.title}, {"thesis_table", o.thesis_table}, {"group_kind", o.group_kind}, {"steps", o.steps},
          {"before_touch_s", o.before_touch_s}, {"thresholds", o.thresholds}, {"area_class", o.area_class},
          {"area_to_touch", o.area_to_touch}, {"figures", o.figures}, {"extra", o.extra}};
}

eval::GraspReportOptions ReportOptionsFromJson(const json& j) {
  eval::GraspReportOptions o;
  o.title = j.value("title", o.title);
  o.thesis_table = j.value("thesis_table", o.thesis_table);
  o.group_kind = j.value("group_kind", o.group_kind);
  o.steps = j.value("steps", o.steps);
  o.before_touch_s = j.value("before_touch_s", o.before_touch_s);
  o.thresholds = j.value("thresholds", o.thresholds);
  o.area_class = j.value("area_class", o.area_class);
  o.area_to_touch = j.value("area_to_touch", o.area_to_touch);
  o.figures = j.value("figures", o.figures);
  o.extra = j.value("extra", json::object());
  return o;
}

PreparedGrasp Prepare(const GraspOptions& o) {
  ValidateGraspOptions(o);
  PreparedGrasp p;
  p.kind = eval::ParseSplitKind(o.split);
  bool images = false;
  for (const auto& n : o.networks) images = images || FindPredictor(n).needs_images;
  std::vector<io::GraspSamples> parts;
  for (const auto& d : o.data) {
    parts.push_back(io::ReadGraspSamples(d, {.images = images}));
    p.data_files.push_back(io::ResolveGraspSamplesPath(d));
  }
  p.samples = io::Concatenate(parts);
  parts.clear();
  if (o.min_class_frames > 0) {
    std::vector<std::string> dropped;
    p.samples = eval::DropRareClasses(p.samples, o.min_class_frames, &dropped);
    LogInfo("dropped {} grasp classes with < {} frames; {} remain", dropped.size(), o.min_class_frames, p.samples.num_classes() - 1);
    p.summary["dropped_classes"] = dropped;
  }
  if (o.min_class_groups > 0) {
    std::vector<std::string> dropped;
    const std::vector<std::int32_t>& group = p.kind == eval::SplitKind::kSubject ? p.samples.subject
                                             : p.kind == eval::SplitKind::kObject  ? p.samples.object
                                                                                   : p.samples.trial;
    p.samples = eval::DropClassesOfFewGroups(p.samples, group, o.min_class_groups, &dropped);
    LogInfo("dropped {} grasp classes seen in < {} {} groups; {} remain", dropped.size(), o.min_class_groups, eval::SplitName(p.kind),
            p.samples.num_classes() - 1);
    p.summary["dropped_classes_few_groups"] = dropped;
  }
  if (o.frame_stride > 1) {
    const std::int64_t before = p.samples.size();
    p.samples = eval::SubsampleFrames(p.samples, o.frame_stride);
    LogInfo("--frame-stride {}: {} of {} frames kept", o.frame_stride, p.samples.size(), before);
  }
  if (!o.folds_file.empty()) {
    p.folds = eval::ReadFoldPlan(o.folds_file);
    if (p.folds.kind != p.kind)
      throw UsageError(fmt::format("--folds-file {} is a {} split, but --split is {}", o.folds_file, eval::SplitName(p.folds.kind), o.split));
    eval::CheckFoldPlan(p.folds, p.samples, o.folds_file);
  } else {
    p.folds = eval::MakeFolds(p.samples, {.kind = p.kind, .k = o.k, .seed = o.seed});
  }

  eval::GraspReportOptions& ro = p.report;
  ro.title = o.title.empty() ? fmt::format("Grasp prediction, leave-one-{}-out", eval::SplitName(p.kind)) : o.title;
  if (p.kind == eval::SplitKind::kKFold && o.title.empty()) ro.title = fmt::format("Grasp prediction, {}-fold cross-validation", p.folds.folds.size());
  ro.thesis_table = o.thesis_table;
  ro.group_kind = GroupKind(p.kind);
  ro.steps = o.steps;
  ro.before_touch_s = o.before_touch_ms / 1000.0;
  ro.area_class = o.area_class;
  ro.area_to_touch = o.area_to_touch;
  ro.figures = o.figures;
  ro.config_toml = RunConfigToml(o.config_toml, "grasp");
  if (o.frame_stride > 1)
    ro.extra["frame_stride"] = {{"stride", o.frame_stride},
                                {"note", "every stride-th video frame of each trial (fps / stride); LSTM windows L / stride frames"}};
  Provenance prov = BaseProvenance(o);
  for (const auto& f : p.data_files) prov.AddInput(f);
  ro.provenance = prov.ToJson();
  if (!o.groups_file.empty()) p.samples = eval::ApplyGrouping(p.samples, eval::ReadGrouping(o.groups_file));
  return p;
}

Plan MakePlan(const GraspOptions& o, const eval::FoldPlan& folds) {
  Plan plan;
  plan.experiment = "grasp";
  plan.report_dir = o.report;
  for (std::size_t k = 0; k < folds.folds.size(); ++k)
    plan.folds.push_back({static_cast<int>(k), folds.folds[k].name, FoldDir(o.report, static_cast<int>(k), folds.folds[k].name)});
  // The task experiment's second pass needs the first pass's grouping: no array of its own.
  if (o.cocluster_groups == 0) plan.fold_command = FoldArgv(o, {{"--fold", "env"}});
  if (!o.argv.empty()) plan.merge_command = {o.argv.front(), "merge", "--report", o.report.string()};
  return plan;
}

void WritePlanFiles(const GraspOptions& o, const PreparedGrasp& p, OtherRun other) {
  if (std::getenv(kChildEnv) == nullptr) {
    RunRecord record;
    record.experiment = "grasp";
    record.config_toml = p.report.config_toml;
    record.provenance = p.report.provenance;
    record.report = ReportOptionsToJson(p.report);
    WriteOrCheckRunRecord(o.report, record, other);
  }
  const fs::path plan_file = o.report / "folds.json";
  if (fs::exists(plan_file)) {
    // Every process of a run makes the same plan; a different one is another run's folder.
    const eval::FoldPlan old = eval::ReadFoldPlan(plan_file);
    bool same = old.kind == p.folds.kind && old.folds.size() == p.folds.folds.size();
    for (std::size_t k = 0; same && k < old.folds.size(); ++k)
      same = old.folds[k].name == p.folds.folds[k].name && old.folds[k].test_trials == p.folds.folds[k].test_trials &&
             old.folds[k].train_trials == p.folds.folds[k].train_trials;
    if (!same)
      throw ConfigError(fmt::format("{}: planned other folds than this run's (another split or data); use another --report", plan_file.string()));
  } else {
    eval::WriteFoldPlan(plan_file, p.folds);
  }
}

void RunFoldOn(const GraspOptions& o, const PreparedGrasp& p, int k) {
  const eval::Fold& fold = p.folds.folds[static_cast<std::size_t>(k)];
  const fs::path dir = FoldDir(o.report, k, fold.name);
  if (eval::FoldComplete(dir)) {
    LogInfo("fold {} ({}): finished before, skipped ({})", k, fold.name, dir.string());
    return;
  }
  const LogTee log(dir / "log.txt");
  LogInfo("fold {} ({}): {} test trials, {} training trials, {} threads", k, fold.name, fold.test_trials.size(), fold.train_trials.size(),
          o.threads);
  const io::GraspSamples train = io::SelectTrials(p.samples, eval::TrialMask(p.samples, fold.train_trials));
  eval::FoldOutput out;
  out.name = fold.name;
  out.index = k;
  out.test = io::SelectTrials(p.samples, eval::TrialMask(p.samples, fold.test_trials));
  out.networks = o.networks;
  // threads: the numbers of the libtorch networks depend on it in the last digits (docs/eval.md).
  out.info = {{"split", eval::SplitName(p.kind)}, {"networks", json::object()}, {"threads", o.threads},
              {"train_frames", train.size()}, {"test_frames", out.test.size()}};
  const PredictorSettings settings = SettingsOf(o);
  Provenance prov = Provenance::FromJson(p.report.provenance);
  prov.created_utc = UtcNowIso8601();
  for (const auto& network : o.networks) {
    ThrowIfInterrupted();
    json info = json::object();
    const double earlier_s = EarlierSeconds(dir, network);
    const auto t0 = std::chrono::steady_clock::now();
    const double cpu0 = ProcessCpuSeconds();
    const auto elapsed = [&] { return earlier_s + std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(); };
    PredictorRun run{&train, &out.test, dir / "models" / network, prov};
    try {
      out.likelihoods.push_back(FindPredictor(network).predict(settings, run, &info));
    } catch (const Interrupted&) {
      SaveEarlierSeconds(dir, network, elapsed());
      LogWarn("fold {} ({}) {}: interrupted; its state is saved in {}. To continue, run the same command again "
              "(finished folds are skipped, this one resumes where it stopped; no --resume needed)",
              k, fold.name, network, dir.string());
      throw;
    }
    info["seconds"] = elapsed();
    // This process's part only (a resumed fold's earlier CPU is not recorded): the figure
    // to size cluster jobs by, as wall time on a shared node also counts the neighbours.
    info["cpu_seconds"] = ProcessCpuSeconds() - cpu0;
    if (earlier_s > 0) info["seconds_before_resume"] = earlier_s;
    const eval::ErrorRates e = eval::ComputeErrors(out.test.label, eval::Argmax(out.likelihoods.back()));
    LogInfo("fold {} ({}) {}: error {:.3f}, grasp error {:.3f} ({:.1f} s, {:.1f} CPU-s)", k, fold.name, network, e.error,
            e.grasp_error, info["seconds"].get<double>(), info["cpu_seconds"].get<double>());
    out.info["networks"][network] = info;
  }
  out.test.provenance = prov;
  eval::WriteFoldOutput(dir, out);
  fs::remove(dir / "elapsed.json");
}

// Every fold of `p` that has not finished, then the fold outputs in plan order.
std::vector<eval::FoldOutput> RunAllFolds(const GraspOptions& o, const PreparedGrasp& p,
                                          const std::vector<std::pair<std::string, std::string>>& child_set) {
  std::vector<int> missing;
  for (std::size_t k = 0; k < p.folds.folds.size(); ++k)
    if (!eval::FoldComplete(FoldDir(o.report, static_cast<int>(k), p.folds.folds[k].name))) missing.push_back(static_cast<int>(k));
  if (missing.size() < p.folds.folds.size())
    LogInfo("{} of {} folds finished before; running the other {}", p.folds.folds.size() - missing.size(), p.folds.folds.size(), missing.size());
  if (o.jobs > 1 && missing.size() > 1) {
    if (o.argv.empty()) throw UsageError("--jobs > 1 needs the command line to start fold processes (GraspOptions::argv)");
    const int jobs = std::min<int>(o.jobs, static_cast<int>(missing.size()));
    const int threads_each = std::max(1, o.threads / jobs);
    LogInfo("running {} folds as up to {} processes with {} threads each", missing.size(), jobs, threads_each);
    RunFoldProcesses(missing, jobs, [&](int k) {
      std::vector<std::pair<std::string, std::string>> set = child_set;
      set.insert(set.end(), {{"--fold", std::to_string(k)}, {"--threads", std::to_string(threads_each)}, {"--quiet", ""}});
      std::vector<std::string> drop = PerProcessOptions();
      for (const auto& [key, value] : child_set) drop.push_back(key);
      return EditArgv(o.argv, drop, PerProcessFlags(), set);
    });
  } else {
    for (const int k : missing) RunFoldOn(o, p, k);
  }
  std::vector<eval::FoldOutput> outputs;
  for (std::size_t k = 0; k < p.folds.folds.size(); ++k)
    outputs.push_back(eval::ReadFoldOutput(FoldDir(o.report, static_cast<int>(k), p.folds.folds[k].name)));
  return outputs;
}

}  // namespace internal

void ValidateGraspOptions(const GraspOptions& o) {
  eval::ParseSplitKind(o.split);
  if (o.networks.empty()) throw UsageError("--networks: at least one network");
  for (const auto& n : o.networks) FindPredictor(n);
  if (o.checkpoint != "last" && o.checkpoint != "best") throw UsageError("--checkpoint: expected last or best, got '" + o.checkpoint + "'");
  if (o.jobs < 1) throw UsageError("--jobs: expected >= 1");
  if (o.threads < 1) throw UsageError("--threads: expected >= 1");
  if (o.report.empty()) throw UsageError("--report: an output folder is needed");
  if (o.cocluster_groups > 0 && !o.groups_file.empty()) throw UsageError("--cocluster-groups and --groups exclude each other");
  if (o.cocluster_groups > 0 &&
      std::find(o.networks.begin(), o.networks.end(), o.cocluster_network) == o.networks.end())
    throw UsageError(fmt::format("--cocluster-network '{}' is not among --networks", o.cocluster_network));
  const bool trains = std::any_of(o.networks.begin(), o.networks.end(), [](const std::string& n) { return n != "centroid"; });
  if (trains && !o.train_configs.empty() && !fs::is_directory(o.train_configs))
    throw ConfigError(fmt::format("--train-configs {}: no such folder (run from the repository root or pass --train-configs)",
                                  o.train_configs));
  if (!o.groups_file.empty() && !fs::is_regular_file(o.groups_file))
    throw ConfigError(fmt::format("--groups {}: no such file", o.groups_file));
  if (!o.folds_file.empty() && !fs::is_regular_file(o.folds_file))
    throw ConfigError(fmt::format("--folds-file {}: no such file", o.folds_file));
}

Plan PlanGrasp(const GraspOptions& o) {
  const internal::PreparedGrasp p = internal::Prepare(o);
  internal::WritePlanFiles(o, p, OtherRun::kRefuse);
  return internal::MakePlan(o, p.folds);
}

PlannedFold RunGraspFold(const GraspOptions& o, const std::string& fold) {
  if (o.cocluster_groups > 0)
    throw UsageError("--cocluster-groups needs every fold of the first pass; run without --fold, or pass --groups FILE from a finished grouping");
  const internal::PreparedGrasp p = internal::Prepare(o);
  const int k = SelectFold(fold, p.folds.folds.size());
  internal::WritePlanFiles(o, p, OtherRun::kRefuse);
  internal::RunFoldOn(o, p, k);
  return internal::MakePlan(o, p.folds).folds[static_cast<std::size_t>(k)];
}

json RunGrasp(const GraspOptions& o) {
  internal::PreparedGrasp p = internal::Prepare(o);
  std::vector<std::pair<std::string, std::string>> child_set;
  if (o.cocluster_groups > 0) {
    // Task experiment: first pass on the fine classes, co-cluster its confusion matrix, rerun on groups.
    GraspOptions o1 = o;
    o1.networks = {o.cocluster_network};  // only the network whose confusion is co-clustered
    o1.cocluster_groups = 0;
    o1.report = o.report / "stage1";
    o1.title = p.report.title + " — first pass on all common grasps";
    o1.thesis_table.clear();
    internal::PreparedGrasp p1 = p;
    p1.report.title = o1.title;
    p1.report.thesis_table.clear();
    internal::WritePlanFiles(o1, p1, OtherRun::kReplace);
    const std::vector<eval::FoldOutput> first = internal::RunAllFolds(
        o1, p1, {{"--cocluster-groups", "0"}, {"--networks", o.cocluster_network}, {"--report", o1.report.string()}});
    const json r1 = eval::WriteGraspReport(first, p1.report, o1.report / "report");
    // Co-clustered: confusion among the grasps on grasp frames (GraspConfusionCounts), so a
    // network that often answers idle still says which grasps look alike.
    const int classes = p.samples.num_classes();
    Eigen::MatrixXd counts = Eigen::MatrixXd::Zero(classes, classes);
    for (const auto& f : first) {
      const auto at = std::find(f.networks.begin(), f.networks.end(), o.cocluster_network);
      if (at == f.networks.end())
        throw Error(fmt::format("stage 1 fold {}: no '{}' predictions (delete {} to recompute)", f.name, o.cocluster_network, o1.report.string()));
      counts.bottomRightCorner(classes - 1, classes - 1) +=
          eval::GraspConfusionCounts(f.test.label, f.likelihoods[static_cast<std::size_t>(at - f.networks.begin())]);
    }
    // Fewer grasp classes left than groups asked for (small scales, dropped classes): one group per class at most.
    const int k = std::min(o.cocluster_groups, classes - 1);
    if (k < o.cocluster_groups)
      LogWarn("co-clustering: {} groups asked for, but only {} grasp classes remain; using {} groups", o.cocluster_groups, classes - 1, k);
    const eval::ClassGrouping grouping = eval::GroupClassesByConfusion(counts, p.samples.class_names, k, o.seed);
    if (static_cast<int>(grouping.members.size()) < k)
      LogWarn("co-clustering: {} groups asked for, {} found (k-means left a cluster of columns only)", k, grouping.members.size());
    eval::WriteGrouping(o.report / "grouping.json", grouping);
    json g = json::array();
    for (std::size_t i = 0; i < grouping.members.size(); ++i) g.push_back({{"name", grouping.group_names[i]}, {"members", grouping.members[i]}});
    p.report.extra["cocluster_grouping"] = {{"network", o.cocluster_network}, {"k", k}, {"k_requested", o.cocluster_groups},
                                            {"k_found", grouping.members.size()}, {"groups", g},
                                            {"confusion", "grasp frames, most likely grasp class (idle ignored)"},
                                            {"first_pass_mean_error", r1["results"][o.cocluster_network]["mean_error"]},
                                            {"first_pass_mean_grasp_error", r1["results"][o.cocluster_network]["mean_grasp_error"]},
                                            {"first_pass_classes", classes}};
    if (p.summary.contains("dropped_classes")) p.report.extra["dropped_classes"] = p.summary["dropped_classes"];
    if (p.summary.contains("dropped_classes_few_groups")) p.report.extra["dropped_classes_few_groups"] = p.summary["dropped_classes_few_groups"];
    p.samples = eval::ApplyGrouping(p.samples, grouping);
    child_set = {{"--groups", (o.report / "grouping.json").string()}, {"--cocluster-groups", "0"}};
    LogInfo("co-clustering: {} grasp classes -> {} groups (report_dir/grouping.json)", counts.rows() - 1, grouping.members.size());
  }
  internal::WritePlanFiles(o, p, OtherRun::kReplace);
  const std::vector<eval::FoldOutput> outputs = internal::RunAllFolds(o, p, child_set);
  json r = eval::WriteGraspReport(outputs, p.report, o.report);
  r["summary"] = p.summary;
  return r;
}

}  // namespace handpose::experiment
