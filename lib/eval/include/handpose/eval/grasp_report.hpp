// Results and report of a grasp-prediction cross-validation (thesis §6.6-§6.8, §7.3, §8.2)
// from its finished folds: error / grasp error table per held-out group (Tables 6.2-6.5, 7.2
// layout), confusion matrices (Fig. 6.15), paired t-test, likelihood area plots (Fig. 6.16,
// 8.3), accuracy over normalised time (Fig. 6.17) and before the touching point (Fig. 6.18),
// accuracy at the touching point (§8.2); all beside the thesis's numbers when it has them.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "handpose/eval/fold_output.hpp"

namespace handpose::eval {

struct GraspReportOptions {
  std::string title = "Grasp prediction";
  std::string thesis_table;           // "6.2", "6.3", "6.4", "6.5", "7.2" or "" (no comparison)
  std::string group_kind = "Subject";  // row label prefix: Object, Subject, Trial, Fold
  int steps = 50;                     // normalised time steps (Fig. 6.16, 6.17)
  double before_touch_s = 0.625;      // Fig. 6.18 window
  std::vector<double> thresholds = {0.7, 0.9};
  int area_class = 1;                 // grasp class of the area plots; <= 0: one plot per grasp class
  bool area_to_touch = false;         // normalise grasp begin .. touching point (Fig. 8.3)
  bool figures = true;                // false: no gnuplot figures (tables and results.json only)
  std::string config_toml;            // the merged configuration (written to config.toml)
  nlohmann::json provenance = nlohmann::json::object();
  nlohmann::json extra = nlohmann::json::object();  // e.g. the co-clustering grouping
};

// Every number of the report (results.json's content). Folds must share networks and classes
// (InputError naming the fold otherwise); folds are ordered by index.
nlohmann::json GraspResults(std::vector<FoldOutput> folds, const GraspReportOptions& options);

// DIR/report.md, tables (table-errors, table-thesis-comparison, table-touch: .md/.csv/.tex),
// figures (.png/.svg), results.json, config.toml, provenance.json. Returns results.json's content.
nlohmann::json WriteGraspReport(const std::vector<FoldOutput>& folds, const GraspReportOptions& options,
                                const std::filesystem::path& dir);

std::string NetworkDisplayName(const std::string& network);

}  // namespace handpose::eval
