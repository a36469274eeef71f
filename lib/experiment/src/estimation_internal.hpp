// Shared by estimation.cpp and merge.cpp: the estimation fold plan on disk and the merge.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "handpose/estimation/evaluation.hpp"
#include "handpose/experiment/plan.hpp"
#include "handpose/io/formats.hpp"

namespace handpose::experiment::internal {

using io::kEstimationFoldFormat;
using io::kEstimationFoldsFormat;

struct EstimationFold {
  int index = 0;
  std::string name;   // "test" (train/test pair) or "trial-ID"
  int test_trial = -1;  // loto: the held-out trial id
};

struct EstimationPlan {
  bool loto = false;
  std::vector<EstimationFold> folds;
};

EstimationPlan ReadEstimationPlan(const std::filesystem::path& file);

// Joins the folds (in plan order) as EvaluateLeaveOneTrialOut does; for one pair fold, its result.
estimation::EvaluationResult JoinFolds(const std::vector<estimation::EvaluationResult>& folds, bool loto, int trace_frames);

nlohmann::json MergeEstimation(const RunRecord& record, const EstimationPlan& plan, const std::vector<std::filesystem::path>& fold_dirs,
                               const std::vector<std::string>& missing, const std::filesystem::path& report);

}  // namespace handpose::experiment::internal
