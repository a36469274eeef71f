// Shared by grasp.cpp and merge.cpp: the prepared data of a grasp run and the record of its
// report options.
#pragma once

#include <filesystem>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "handpose/eval/fold_output.hpp"
#include "handpose/eval/grasp_report.hpp"
#include "handpose/eval/splits.hpp"
#include "handpose/experiment/grasp.hpp"
#include "handpose/io/grasp_samples.hpp"

namespace handpose::experiment::internal {

struct PreparedGrasp {
  eval::SplitKind kind = eval::SplitKind::kSubject;
  io::GraspSamples samples;  // after the class drops, the frame stride and --groups
  std::vector<std::filesystem::path> data_files;
  eval::FoldPlan folds;
  eval::GraspReportOptions report;  // with the run's config and provenance
  nlohmann::json summary = nlohmann::json::object();
};

nlohmann::json ReportOptionsToJson(const eval::GraspReportOptions& o);
eval::GraspReportOptions ReportOptionsFromJson(const nlohmann::json& j);
PreparedGrasp Prepare(const GraspOptions& o);
Plan MakePlan(const GraspOptions& o, const eval::FoldPlan& folds);
void WritePlanFiles(const GraspOptions& o, const PreparedGrasp& p, OtherRun other);
void RunFoldOn(const GraspOptions& o, const PreparedGrasp& p, int k);
std::vector<eval::FoldOutput> RunAllFolds(const GraspOptions& o, const PreparedGrasp& p,
                                          const std::vector<std::pair<std::string, std::string>>& child_set);

}  // namespace handpose::experiment::internal
