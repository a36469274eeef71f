// Converts a fitted handpose.estimation_model (lib/estimation) into the runtime's form
// (docs/runtime-format.md): coefficients, input conventions, the touch device and the
// labelling database, optionally PCA-reduced; and measures what a reduction costs in
// labelling accuracy on a test session.
#pragma once

#include <vector>

#include "handpose/core/provenance.hpp"
#include "handpose/estimation/model_file.hpp"
#include "handpose/touch/touch_log.hpp"
#include "handpose/runtime/estimation_model.hpp"

namespace handpose::exporter {

struct ReductionOptions {
  int pca_components = 0;          // > 0: keep this many principal components of the pose space
  double pca_variance = 0.0;       // in (0, 1]: the fewest components explaining this fraction
  std::string Validate() const;    // "" when valid
};

runtime::Device ToRuntimeDevice(const io::DeviceGeometry& device);

// Throws ConfigError for invalid options.
runtime::EstimationModelData ToRuntimeEstimation(const estimation::EstimationModel& model,
                                                 const io::DeviceGeometry& device, const ReductionOptions& reduction,
                                                 const Provenance& provenance);

// Streams every trial of `test` (contacts with their ids, unlabelled) through runtime
// estimators of both models and counts frames whose labels equal the truth.
struct LabellingComparison {
  int frames = 0;                 // frames with at least two contacts
  double accuracy_full = 0, accuracy_reduced = 0;         // streaming (relabel on new ids)
  double accuracy_full_every_frame = 0, accuracy_reduced_every_frame = 0;  // ids dropped: relabel each frame
  double joint_angle_deg_full = 0, joint_angle_deg_reduced = 0;  // mean error, streaming
};
LabellingComparison CompareLabelling(const runtime::EstimationModelData& full, const runtime::EstimationModelData& reduced,
                                     const estimation::TrainingSet& test);

}  // namespace handpose::exporter
