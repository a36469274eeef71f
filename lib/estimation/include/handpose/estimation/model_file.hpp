// A trained encoding model (the output of handpose-fit) and its HDF5 file kind
// `handpose.estimation_model` (docs/data-format.md): encoding, coefficients, DOF names
// and units, input conventions, fit diagnostics, the labelling pose database, provenance.
#pragma once

#include <filesystem>

#include "handpose/core/provenance.hpp"
#include "handpose/estimation/encoding_estimator.hpp"
#include "handpose/estimation/training_set.hpp"
#include "handpose/io/formats.hpp"

namespace handpose::estimation {

inline constexpr const char* kModelFormat = io::kEstimationModelFormat;
inline constexpr int kModelFormatVersion = io::kEstimationModelFormatVersion;

struct EstimationModel {
  PolynomialEncoder encoder;
  PoseLayout layout;
  double lifted_value_in = -1.0;
  Eigen::MatrixXd database;  // M x n_dof training poses, root_tx/ty relative to the leftmost contact
  PoseSpaceOptions space;
  EncoderFitOptions fit_options;
  EncoderFitSummary fit_summary;
  Provenance provenance;

  EncodingEstimator MakeEstimator() const;
};

// Fits the encoder on every frame with a contact and keeps those frames' relative poses
// as the labelling database. Throws InputError when the set has no such frame.
EstimationModel TrainEncodingModel(const TrainingSet& set, const EncoderFitOptions& options,
                                   double lifted_value_in = -1.0, const PoseSpaceOptions& space = {});

void WriteEstimationModel(const std::filesystem::path& path, const EstimationModel& model);
// Throws IoError / InputError naming the file and the dataset.
EstimationModel ReadEstimationModel(const std::filesystem::path& path);

}  // namespace handpose::estimation
