// Cross-validated grasp prediction (thesis §6.6-6.8, §7.3, §8.2) as plan / run one fold /
// merge: per fold, every predictor of `networks` (experiment/predictors.hpp) is trained on
// the training trials and predicts the held-out ones into REPORT/folds/fold-NN-NAME/; the
// merge writes eval::WriteGraspReport's report. RunGrasp does all of it in one call, with
// the folds in this process or as `jobs` child processes.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "handpose/core/config_dir.hpp"
#include "handpose/eval/grasp_report.hpp"
#include "handpose/experiment/plan.hpp"

namespace handpose::experiment {

struct GraspOptions {
  std::vector<std::string> data;  // grasp sample files or folders holding samples.h5 (concatenated)
  std::string split = "subject";  // object | subject | trial | kfold
  int k = 5;                      // kfold
  std::string folds_file;         // a fold plan to use instead of making one
  std::vector<std::string> networks = {"hand", "gaze", "combined"};
  int epochs = 0, sequence_length = 0, frame_stride = 1;  // 0: the network config's
  // Folder of <network><suffix>.toml; it must exist when a network is trained. Default: the
  // shipped configs/train (core/config_dir.hpp). "" = prediction's built-in configs.
  std::string train_configs = ShippedConfigOrDefault("train");
  std::string config_suffix;
  std::string checkpoint = "last";  // last | best
  std::filesystem::path report;
  std::string title, thesis_table;
  int min_class_frames = 0, min_class_groups = 0;
  int cocluster_groups = 0;
  std::string cocluster_network = "hand";
  std::string groups_file;
  int steps = 50, area_class = 1, centroid_window = 10;
  double before_touch_ms = 625;
  bool area_to_touch = false, figures = true;

  std::uint64_t seed = 1;
  int threads = 1;
  int jobs = 1;             // folds as child processes (RunGrasp)
  bool show_progress = true;
  std::string tool = "handpose-crossval grasp";
  std::string config_toml;  // the merged configuration (recorded without per-process keys)
  std::string command_line;
  std::vector<std::string> argv;  // the command that started the run: fold / child / Slurm commands derive from it
  // Test hook (as TrainOptions::interrupt_after_batches): raise Interrupted in a network's
  // training after this many batches. -1 = never.
  std::int64_t interrupt_after_batches = -1;
};

// UsageError for bad options (unknown network, a torch network without libtorch, ...).
void ValidateGraspOptions(const GraspOptions& options);

// Reads the data, makes (or reads) the folds, writes REPORT/folds.json and REPORT/run.json
// (checked against an existing run.json); nothing is trained. The task experiment's
// co-clustering needs every first-pass fold, so its plan is the second pass's, made after it.
Plan PlanGrasp(const GraspOptions& options);

// Trains and predicts one fold into its folder (skipped when DONE), its log in log.txt.
// `fold`: an index, or "env" (SelectFold). Returns the fold.
PlannedFold RunGraspFold(const GraspOptions& options, const std::string& fold);

// Plan, every missing fold (in this process or as options.jobs processes), merge.
nlohmann::json RunGrasp(const GraspOptions& options);

}  // namespace handpose::experiment
