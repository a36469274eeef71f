// The chapter-4 experiment (estimation from tablet touches, thesis §4.4) as plan / run one
// fold / merge: a train/test session pair is one fold ("test"); --loto makes one fold per
// trial of the training session ("trial-ID"), each trained on the other trials. Every fold
// writes REPORT/folds/fold-NN-NAME/ (the per-frame results, DONE last); the merge joins the
// folds as estimation::EvaluateLeaveOneTrialOut does and writes the report
// (experiment/estimation_report.hpp).
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "handpose/core/config_dir.hpp"
#include "handpose/experiment/plan.hpp"

namespace handpose::experiment {

struct EstimationOptions {
  std::string train, test;  // handpose.session files; test empty with loto
  bool loto = false;
  std::filesystem::path report;
  std::string hand_model = ShippedConfigOrDefault("hand/default-48dof.toml");  // core/config_dir.hpp
  std::vector<std::string> methods = {"linear", "quadratic", "cubic", "nn", "pcb_ik", "ceres_ik"};
  int pcb_iterations = 100;
  int timing_repeats = 21;
  int trace_iterations = 200;
  int trace_frames = 300;
  double lifted_value_in = -1.0;
  double ridge = 0.0;
  double translation_scale_per_cm = 0.01;
  double min_combination_share = 0.01;
  std::string nn_method = "kdtree";  // kdtree | brute_force

  std::uint64_t seed = 1;
  int threads = 1;
  int jobs = 1;
  std::string tool = "handpose-crossval estimation";
  std::string config_toml;
  std::string command_line;
  std::vector<std::string> argv;  // the command that started the run (fold, child and Slurm commands)
};

// UsageError / ConfigError for bad options or a missing input path.
void ValidateEstimationOptions(const EstimationOptions& options);

// Writes REPORT/folds.json and REPORT/run.json (checked against an existing one); runs nothing.
Plan PlanEstimation(const EstimationOptions& options);

// Evaluates one fold into its folder (skipped when DONE), its log in log.txt. `fold`: an
// index, or "env" (SelectFold). Returns the fold.
PlannedFold RunEstimationFold(const EstimationOptions& options, const std::string& fold);

// Plan, every missing fold (here or as options.jobs processes), merge; results.json's content.
nlohmann::json RunEstimation(const EstimationOptions& options);

}  // namespace handpose::experiment
