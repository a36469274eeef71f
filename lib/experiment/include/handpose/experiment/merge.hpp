// Merging a planned run's finished folds into its report: the grasp and the estimation
// experiments alike (REPORT/run.json says which). The report is the one the all-in-one run
// writes: the same results.json, report.md, config.toml and provenance (those of the run,
// recorded when it was planned, not of the merge).
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace handpose::experiment {

struct MergeOptions {
  std::filesystem::path run_dir;   // holds folds.json, run.json and folds/
  std::filesystem::path report;    // "" = run_dir
  std::vector<std::filesystem::path> fold_dirs;  // empty: the planned folders
  // Merge the finished folds only; the report's first line then says which are missing.
  bool allow_incomplete = false;
  std::string title, thesis_table;  // grasp report overrides ("" = the run's)
  bool no_figures = false;
};

// Checks the fold folders against the plan: UsageError naming every missing or unfinished
// fold unless allow_incomplete; InputError for a fold folder of another run. Returns
// results.json's content.
nlohmann::json Merge(const MergeOptions& options);

// The planned fold names of REPORT/folds.json (grasp or estimation).
std::vector<std::string> PlannedFoldNames(const std::filesystem::path& run_dir);

}  // namespace handpose::experiment
