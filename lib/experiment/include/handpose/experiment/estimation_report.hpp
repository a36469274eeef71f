// The chapter-4 report (thesis Tables 4.1-4.3, Figures 4.3 and 4.6, plus smoothness and
// per-combination tables): one function per table and figure, the checked findings, the
// thesis's numbers, results.json and report.md, all from one estimation::EvaluationResult.
#pragma once

#include <array>
#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "handpose/estimation/evaluation.hpp"
#include "handpose/report/figure.hpp"
#include "handpose/report/table.hpp"

namespace handpose::experiment {

struct EstimationReportInfo {
  std::string train, test;  // session paths as given
  bool loto = false;
  int pcb_iterations = 100;
  double lifted_value_in = -1.0;
  double min_combination_share = 0.01;
  std::string title_note;   // a line placed first in report.md ("" = none)
  std::string config_toml;  // written to config.toml
  nlohmann::json provenance = nlohmann::json::object();
  nlohmann::json experiment = nlohmann::json::object();  // inputs, options and frame counts of the run
};

// The thesis's numbers (Tables 4.1a/b, 4.2, 4.3), as in its text.
struct ThesisErrorRow {
  double dist_mean, dist_sem, angle_mean, angle_sem;
};
const std::map<std::string, ThesisErrorRow>& ThesisTable41a();
const std::map<std::string, ThesisErrorRow>& ThesisTable41b();
const std::map<std::string, std::array<double, 4>>& ThesisTable42();  // % for 2..5 fingers
const std::map<std::string, double>& ThesisTable43();                  // ms per pose

std::string MethodDisplayName(const std::string& method);

// Tables (each also written as .md/.csv/.tex by WriteEstimationReport).
report::Table EstimationErrorTable(const estimation::EvaluationResult& r, const char* mode,
                                   const std::map<std::string, ThesisErrorRow>* thesis, const std::string& caption,
                                   const std::string& label);
report::Table LabellingAccuracyTable(const estimation::EvaluationResult& r);  // Table 4.2
report::Table TimingTable(const estimation::EvaluationResult& r, int pcb_iterations);  // Table 4.3
// Smoothness per method and label mode (frame-to-frame change), and its table.
using SmoothnessByMethod = std::map<std::string, std::map<std::string, estimation::Smoothness>>;
SmoothnessByMethod MeasureSmoothnessByMethod(const estimation::EvaluationResult& r, const estimation::PoseLayout& layout);
report::Table SmoothnessTable(const estimation::EvaluationResult& r, const estimation::PoseLayout& layout,
                              const SmoothnessByMethod& smooth);
report::Table CombinationTable(const estimation::EvaluationResult& r);

// Figures; nullopt when the run has nothing to plot.
std::optional<report::LineFigure> WristYawFigure(const estimation::EvaluationResult& r, const estimation::PoseLayout& layout);  // Fig. 4.6
std::optional<report::LineFigure> SmoothnessFigure(const estimation::EvaluationResult& r, const estimation::PoseLayout& layout);
std::optional<report::LineFigure> PcbTraceFigure(const estimation::EvaluationResult& r, int pcb_iterations, bool angle);  // Fig. 4.3

struct Finding {
  std::string claim;
  std::optional<bool> reproduced;  // nullopt: not evaluated
  std::string detail;
  bool timing_detail = false;  // detail quotes measured times (differ between runs): scripts/compare-results skips it
};
std::vector<Finding> CheckFindings(const estimation::EvaluationResult& r);

// Every number of the report (results.json's content).
nlohmann::json EstimationResults(const estimation::EvaluationResult& r, const estimation::PoseLayout& layout,
                                 const EstimationReportInfo& info);

struct EstimationReportFiles {
  nlohmann::json results;
  std::vector<std::filesystem::path> tables, figures;
};
// DIR/report.md, results.json, config.toml, provenance.json, the tables and figures.
EstimationReportFiles WriteEstimationReport(const estimation::EvaluationResult& r, const estimation::PoseLayout& layout,
                                            const EstimationReportInfo& info, const std::filesystem::path& dir);

}  // namespace handpose::experiment
