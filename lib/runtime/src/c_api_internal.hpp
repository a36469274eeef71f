// What the C handle hp_model wraps (one loaded model of either kind); shared by the C ABI
// sources. Not part of the installed interface.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "handpose/runtime/estimation_model.hpp"
#include "handpose/runtime/grasp_model.hpp"
#include "handpose/runtime/runtime_file.hpp"
#include "handpose/runtime/streaming_estimator.hpp"

struct hp_model {
  std::shared_ptr<const handpose::runtime::EstimationModel> estimation;
  std::shared_ptr<const handpose::runtime::GraspModel> grasp;
};

namespace handpose::runtime::internal {

std::unique_ptr<hp_model> LoadModel(const RuntimeFile& file);
const std::vector<std::string>& DofNames(const hp_model& model);

}  // namespace handpose::runtime::internal
