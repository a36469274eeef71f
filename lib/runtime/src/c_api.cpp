// The C ABI over the C++ runtime: exceptions stop here and become hp_status codes with a
// thread-local message; a mutex per estimator makes concurrent calls on one handle safe.
#include <cstdio>
#include <cstring>
#include <mutex>
#include <new>

#include "c_api_internal.hpp"
#include "handpose/runtime/streaming_predictor.hpp"
#include "handpose_runtime.h"

namespace {

thread_local char g_error[512] = "";

hp_status SetError(hp_status status, const char* message) {
  std::snprintf(g_error, sizeof(g_error), "%s", message);
  return status;
}
hp_status Ok() {
  g_error[0] = '\0';
  return HP_OK;
}
hp_status FromStatus(handpose::runtime::Status s, const char* message) {
  const auto status = static_cast<hp_status>(static_cast<int>(s));
  if (s == handpose::runtime::Status::kOk) return Ok();
  return SetError(status, message);
}

template <typename F>
hp_status Guard(F&& f) {
  try {
    return f();
  } catch (const handpose::runtime::RuntimeError& e) {
    return FromStatus(e.status(), e.what());
  } catch (const std::bad_alloc&) {
    return SetError(HP_ERR_INTERNAL, "out of memory");
  } catch (const std::exception& e) {
    return SetError(HP_ERR_INTERNAL, e.what());
  } catch (...) {
    return SetError(HP_ERR_INTERNAL, "unknown exception");
  }
}

}  // namespace

struct hp_estimator {
  std::mutex mutex;
  handpose::runtime::StreamingEstimator estimator;
  explicit hp_estimator(std::shared_ptr<const handpose::runtime::EstimationModel> m) : estimator(std::move(m)) {}
};

struct hp_predictor {
  std::mutex mutex;
  handpose::runtime::StreamingPredictor predictor;
  hp_predictor(std::shared_ptr<const handpose::runtime::GraspModel> m, handpose::runtime::PredictionMode mode)
      : predictor(std::move(m), mode) {}
};

namespace {

const std::vector<std::string>* GraspNames(const hp_model* model, bool classes) {
  if (model == nullptr || !model->grasp) return nullptr;
  return classes ? &model->grasp->data().class_names : &model->grasp->data().channel_names;
}

const char* NameAt(const std::vector<std::string>* names, int index) {
  if (names == nullptr || index < 0 || index >= static_cast<int>(names->size())) return nullptr;
  return (*names)[static_cast<std::size_t>(index)].c_str();
}

}  // namespace

extern "C" {

HP_API const char* hp_version(void) { return "0.1.0"; }
HP_API uint32_t hp_format_version(void) { return handpose::runtime::kFormatVersion; }
HP_API const char* hp_last_error(void) { return g_error; }

HP_API const char* hp_status_name(hp_status status) {
  return handpose::runtime::StatusName(static_cast<handpose::runtime::Status>(static_cast<int>(status)));
}

HP_API hp_status hp_model_load(const char* path, hp_model** out) {
  if (path == nullptr || out == nullptr) return SetError(HP_ERR_ARGUMENT, "hp_model_load: null argument");
  *out = nullptr;
  return Guard([&] {
    *out = handpose::runtime::internal::LoadModel(handpose::runtime::ReadRuntimeFile(path)).release();
    return Ok();
  });
}

HP_API hp_status hp_model_load_memory(const void* data, size_t size, hp_model** out) {
  if (data == nullptr || out == nullptr) return SetError(HP_ERR_ARGUMENT, "hp_model_load_memory: null argument");
  *out = nullptr;
  return Guard([&] {
    *out = handpose::runtime::internal::LoadModel(
               handpose::runtime::Parse(static_cast<const unsigned char*>(data), size, "<memory>"))
               .release();
    return Ok();
  });
}

HP_API void hp_model_free(hp_model* model) { delete model; }

HP_API int hp_model_kind(const hp_model* model) {
  if (model == nullptr) return -1;
  return model->estimation ? HP_KIND_ESTIMATION : HP_KIND_GRASP_PREDICTION;
}

HP_API int hp_model_num_dofs(const hp_model* model) {
  if (model == nullptr) return -1;
  return handpose::runtime::internal::DofNames(*model).size() > 0
             ? static_cast<int>(handpose::runtime::internal::DofNames(*model).size())
             : 0;
}

HP_API const char* hp_model_dof_name(const hp_model* model, int dof) {
  if (model == nullptr) return nullptr;
  const auto& names = handpose::runtime::internal::DofNames(*model);
  if (dof < 0 || dof >= static_cast<int>(names.size())) return nullptr;
  return names[static_cast<std::size_t>(dof)].c_str();
}

HP_API hp_status hp_estimator_create(const hp_model* model, hp_estimator** out) {
  if (model == nullptr || out == nullptr) return SetError(HP_ERR_ARGUMENT, "hp_estimator_create: null argument");
  *out = nullptr;
  if (!model->estimation)
    return SetError(HP_ERR_KIND, "hp_estimator_create: expected an estimation model, got a grasp-prediction model");
  return Guard([&] {
    *out = new hp_estimator(model->estimation);
    return Ok();
  });
}

HP_API void hp_estimator_free(hp_estimator* estimator) { delete estimator; }

HP_API hp_status hp_estimator_set_units(hp_estimator* estimator, int units) {
  if (estimator == nullptr) return SetError(HP_ERR_ARGUMENT, "hp_estimator_set_units: null estimator");
  if (units != HP_UNITS_INCHES && units != HP_UNITS_PIXELS && units != HP_UNITS_NORMALIZED)
    return SetError(HP_ERR_ARGUMENT, "hp_estimator_set_units: expected HP_UNITS_INCHES, _PIXELS or _NORMALIZED");
  const std::lock_guard<std::mutex> lock(estimator->mutex);
  const auto& device = estimator->estimator.model().data().device;
  if (units == HP_UNITS_PIXELS && (device.width_px <= 0 || device.height_px <= 0))
    return SetError(HP_ERR_ARGUMENT, "hp_estimator_set_units: the model's device has no pixel size");
  estimator->estimator.set_units(static_cast<handpose::runtime::InputUnits>(units));
  return Ok();
}

HP_API hp_status hp_estimator_reset(hp_estimator* estimator) {
  if (estimator == nullptr) return SetError(HP_ERR_ARGUMENT, "hp_estimator_reset: null estimator");
  const std::lock_guard<std::mutex> lock(estimator->mutex);
  estimator->estimator.Reset();
  return Ok();
}

HP_API hp_status hp_estimator_update(hp_estimator* estimator, const hp_contact* contacts, int num_contacts,
                                     double* pose, int pose_capacity, hp_frame_info* info) {
  if (estimator == nullptr || pose == nullptr)
    return SetError(HP_ERR_ARGUMENT, "hp_estimator_update: null estimator or pose buffer");
  const std::lock_guard<std::mutex> lock(estimator->mutex);
  auto& est = estimator->estimator;
  if (pose_capacity < est.model().num_dofs()) {
    char msg[128];
    std::snprintf(msg, sizeof(msg), "hp_estimator_update: pose buffer holds %d values, expected %d", pose_capacity,
                  est.model().num_dofs());
    return SetError(HP_ERR_ARGUMENT, msg);
  }
  static_assert(sizeof(hp_contact) == sizeof(handpose::runtime::Contact), "hp_contact layout");
  static_assert(offsetof(hp_contact, x) == offsetof(handpose::runtime::Contact, x), "hp_contact layout");
  handpose::runtime::FrameInfo fi;
  const handpose::runtime::Status s =
      est.Update(reinterpret_cast<const handpose::runtime::Contact*>(contacts), num_contacts, pose, &fi);
  if (info != nullptr) {
    info->num_contacts = fi.num_contacts;
    info->relabelled = fi.relabelled ? 1 : 0;
    info->candidates = fi.candidates;
    info->frames_since_relabel = fi.frames_since_relabel;
    info->confidence = fi.confidence;
    info->label_distance_sq = fi.label_distance_sq;
    for (int c = 0; c < HP_MAX_CONTACTS; ++c) info->finger[c] = fi.finger[static_cast<std::size_t>(c)];
  }
  if (s == handpose::runtime::Status::kNoContacts) {
    g_error[0] = '\0';
    return HP_NO_CONTACTS;
  }
  return FromStatus(s, est.last_error());
}

HP_API int hp_model_num_classes(const hp_model* model) {
  const auto* names = GraspNames(model, true);
  return names ? static_cast<int>(names->size()) : -1;
}
HP_API const char* hp_model_class_name(const hp_model* model, int index) { return NameAt(GraspNames(model, true), index); }
HP_API int hp_model_num_channels(const hp_model* model) {
  const auto* names = GraspNames(model, false);
  return names ? static_cast<int>(names->size()) : -1;
}
HP_API const char* hp_model_channel_name(const hp_model* model, int index) {
  return NameAt(GraspNames(model, false), index);
}
HP_API int hp_model_sequence_length(const hp_model* model) {
  return model != nullptr && model->grasp ? model->grasp->data().sequence_length : -1;
}

HP_API hp_status hp_model_grasp_template(const hp_model* model, int class_index, double* pose, int pose_capacity) {
  // Checked before the buffer, so that an empty buffer sized from hp_model_num_dofs() == 0 is
  // told that the model has no templates rather than that the pointer is NULL.
  if (model == nullptr) return SetError(HP_ERR_ARGUMENT, "hp_model_grasp_template: null model");
  if (!model->grasp)
    return SetError(HP_ERR_ARGUMENT, "hp_model_grasp_template: expected a grasp-prediction model, got an estimation model");
  const auto& templates = model->grasp->data().templates;
  if (templates.size() == 0)
    return SetError(HP_ERR_ARGUMENT,
                    "hp_model_grasp_template: the model has no grasp pose templates (export with --grasp-templates)");
  char msg[160];
  const auto classes = static_cast<int>(templates.cols());
  if (class_index < 0 || class_index >= classes) {
    std::snprintf(msg, sizeof(msg), "hp_model_grasp_template: class index %d outside 0..%d", class_index, classes - 1);
    return SetError(HP_ERR_ARGUMENT, msg);
  }
  if (pose == nullptr) return SetError(HP_ERR_ARGUMENT, "hp_model_grasp_template: null pose buffer");
  const auto dofs = static_cast<int>(templates.rows());
  if (pose_capacity < dofs) {
    std::snprintf(msg, sizeof(msg), "hp_model_grasp_template: pose buffer holds %d values, expected %d", pose_capacity,
                  dofs);
    return SetError(HP_ERR_ARGUMENT, msg);
  }
  for (int d = 0; d < dofs; ++d) pose[d] = templates(d, class_index);
  return Ok();
}

HP_API hp_status hp_predictor_create(const hp_model* model, int mode, hp_predictor** out) {
  if (model == nullptr || out == nullptr) return SetError(HP_ERR_ARGUMENT, "hp_predictor_create: null argument");
  *out = nullptr;
  if (!model->grasp)
    return SetError(HP_ERR_KIND, "hp_predictor_create: expected a grasp-prediction model, got an estimation model");
  if (mode != HP_PREDICT_WINDOWED && mode != HP_PREDICT_STREAMING)
    return SetError(HP_ERR_ARGUMENT, "hp_predictor_create: mode must be HP_PREDICT_WINDOWED or HP_PREDICT_STREAMING");
  return Guard([&] {
    *out = new hp_predictor(model->grasp, static_cast<handpose::runtime::PredictionMode>(mode));
    return Ok();
  });
}

HP_API void hp_predictor_free(hp_predictor* predictor) { delete predictor; }

HP_API hp_status hp_predictor_reset(hp_predictor* predictor) {
  if (predictor == nullptr) return SetError(HP_ERR_ARGUMENT, "hp_predictor_reset: null predictor");
  const std::lock_guard<std::mutex> lock(predictor->mutex);
  predictor->predictor.Reset();
  return Ok();
}

HP_API hp_status hp_predictor_update(hp_predictor* predictor, const float* sample, int num_channels,
                                     float* likelihoods, int likelihoods_capacity) {
  if (predictor == nullptr || sample == nullptr || likelihoods == nullptr)
    return SetError(HP_ERR_ARGUMENT, "hp_predictor_update: null predictor, sample or likelihood buffer");
  const std::lock_guard<std::mutex> lock(predictor->mutex);
  auto& p = predictor->predictor;
  if (likelihoods_capacity < p.model().num_classes()) {
    char msg[128];
    std::snprintf(msg, sizeof(msg), "hp_predictor_update: likelihood buffer holds %d values, expected %d",
                  likelihoods_capacity, p.model().num_classes());
    return SetError(HP_ERR_ARGUMENT, msg);
  }
  return FromStatus(p.Update(sample, num_channels, likelihoods), p.last_error());
}

HP_API hp_status hp_predictor_grasp_pose(hp_predictor* predictor, double* pose, int pose_capacity) {
  if (predictor == nullptr || pose == nullptr)
    return SetError(HP_ERR_ARGUMENT, "hp_predictor_grasp_pose: null predictor or pose buffer");
  const std::lock_guard<std::mutex> lock(predictor->mutex);
  auto& p = predictor->predictor;
  const auto n = static_cast<int>(p.model().data().template_dof_names.size());
  if (n == 0) return SetError(HP_ERR_ARGUMENT, "hp_predictor_grasp_pose: the model has no grasp pose templates");
  if (pose_capacity < n) return SetError(HP_ERR_ARGUMENT, "hp_predictor_grasp_pose: pose buffer too small");
  if (p.frames() == 0) return SetError(HP_ERR_ARGUMENT, "hp_predictor_grasp_pose: no frame since the last reset");
  return FromStatus(p.GraspPose(pose), "hp_predictor_grasp_pose failed");
}

}  // extern "C"
