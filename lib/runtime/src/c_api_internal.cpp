#include "c_api_internal.hpp"

namespace handpose::runtime::internal {

std::unique_ptr<hp_model> LoadModel(const RuntimeFile& file) {
  auto model = std::make_unique<hp_model>();
  if (file.kind == ModelKind::kEstimation) {
    model->estimation = std::make_shared<const EstimationModel>(EstimationModelData::FromFile(file));
    return model;
  }
  model->grasp = std::make_shared<const GraspModel>(GraspModelData::FromFile(file));
  return model;
}

const std::vector<std::string>& DofNames(const hp_model& model) {
  static const std::vector<std::string> none;
  if (model.estimation) return model.estimation->data().dof_names;
  if (model.grasp) return model.grasp->data().template_dof_names;
  return none;
}

}  // namespace handpose::runtime::internal
