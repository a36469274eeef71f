#include "handpose/estimation/model_file.hpp"

#include <fmt/format.h>

#include "handpose/core/error.hpp"
#include "handpose/io/h5_file.hpp"

namespace handpose::estimation {

EncodingEstimator EstimationModel::MakeEstimator() const {
  return EncodingEstimator(encoder, layout, PoseDatabase(layout, database, space), lifted_value_in);
}

EstimationModel TrainEncodingModel(const TrainingSet& set, const EncoderFitOptions& options, double lifted_value_in,
                                   const PoseSpaceOptions& space) {
  Eigen::MatrixXd inputs, targets;
  BuildEncoderProblem(set, lifted_value_in, &inputs, &targets);
  if (inputs.rows() == 0) throw InputError("training set: expected frames with at least one contact, got none");
  EstimationModel model;
  model.encoder = PolynomialEncoder::Fit(inputs, targets, set.layout.wraps, options, &model.fit_summary);
  model.layout = set.layout;
  model.lifted_value_in = lifted_value_in;
  model.database = std::move(targets);
  model.space = space;
  model.fit_options = options;
  return model;
}

void WriteEstimationModel(const std::filesystem::path& path, const EstimationModel& m) {
  std::vector<std::string> units;
  std::vector<std::int8_t> wraps;
  for (int d = 0; d < m.layout.num_dofs(); ++d) {
    units.push_back(m.layout.angular[d] ? "rad" : "cm");
    wraps.push_back(m.layout.wraps[d] ? 1 : 0);
  }
  io::H5Writer w(path, kModelFormat, kModelFormatVersion);
  w.WriteProvenance(m.provenance);
  w.SetAttr("/", "encoding", std::string(EncodingName(m.encoder.encoding())));
  w.SetAttr("/", "lifted_value_in", m.lifted_value_in);
  w.SetAttr("/", "input_origin", "leftmost_contact");
  w.SetAttr("/", "input_units", "in");
  w.WriteMatrix("coefficients", m.encoder.coefficients(), "see dof_units");
  w.WriteStrings("feature_names", FeatureNames(m.encoder.encoding()));
  w.WriteStrings("dof_names", m.layout.dof_names);
  w.WriteStrings("dof_units", units);
  w.WriteVector<std::int8_t>("dof_wraps", wraps);
  w.WriteVector("wrap_center_rad", m.encoder.wrap_center(), "rad");
  w.SetAttr("/fit", "ridge_lambda", m.fit_options.ridge_lambda);
  w.SetAttr("/fit", "rcond", m.fit_options.rcond);
  w.SetAttr("/fit", "robust", std::string(RobustLossName(m.fit_options.robust)));
  w.SetAttr("/fit", "num_samples", static_cast<std::int64_t>(m.fit_summary.num_samples));
  w.SetAttr("/fit", "numerical_rank", static_cast<std::int64_t>(m.fit_summary.numerical_rank));
  w.SetAttr("/fit", "condition_number", m.fit_summary.condition_number);
  w.SetAttr("/fit", "fit_seconds", m.fit_summary.fit_s);
  w.WriteVector("fit/train_rmse", m.fit_summary.train_rmse, "see dof_units");
  w.WriteMatrix("database/relative_poses", m.database, "see dof_units");
  w.SetAttr("/database", "translation_scale_per_cm", m.space.translation_scale_per_cm);
  w.SetAttr("/database", "nn_method", m.space.method == NnMethod::kKdTree ? "kdtree" : "brute_force");
  w.Commit();
}

EstimationModel ReadEstimationModel(const std::filesystem::path& path) {
  const io::H5Reader r(path, kModelFormat, kModelFormatVersion);
  const std::string file = path.string();
  EstimationModel m;
  Encoding encoding;
  try {
    encoding = ParseEncoding(r.ReadAttrString("/", "encoding"));
  } catch (const ConfigError&) {
    throw InputError::At(file, "/encoding", "linear, quadratic or cubic", r.ReadAttrString("/", "encoding"));
  }
  const auto names = r.ReadStrings("dof_names");
  const auto units = r.ReadStrings("dof_units");
  const auto n = static_cast<std::int64_t>(names.size());
  const auto wraps8 = r.ReadVector<std::int8_t>("dof_wraps", n);
  if (static_cast<std::int64_t>(units.size()) != n)
    throw InputError::At(file, "dof_units", fmt::format("{} entries", n), std::to_string(units.size()));
  std::vector<bool> angular, wraps;
  for (std::int64_t d = 0; d < n; ++d) {
    if (units[d] != "rad" && units[d] != "cm")
      throw InputError::At(file, fmt::format("dof_units[{}]", d), "'rad' or 'cm'", "'" + units[d] + "'");
    angular.push_back(units[d] == "rad");
    wraps.push_back(wraps8[d] != 0);
  }
  m.layout = PoseLayout::FromNames(names, angular, wraps, file);
  const Eigen::MatrixXd coefficients = r.ReadMatrixD("coefficients", NumFeatures(encoding), "see dof_units");
  if (coefficients.rows() != n)
    throw InputError::At(file, "coefficients", fmt::format("{} rows (one per DOF)", n), std::to_string(coefficients.rows()));
  if (!coefficients.allFinite()) throw InputError::At(file, "coefficients", "finite values", "NaN/inf");
  const auto center = r.ReadVector<double>("wrap_center_rad", n, "rad");
  m.encoder = PolynomialEncoder(encoding, coefficients, wraps, Eigen::Map<const Eigen::VectorXd>(center.data(), n));
  m.lifted_value_in = r.ReadAttrDouble("/", "lifted_value_in");
  m.database = r.ReadMatrixD("database/relative_poses", n, "see dof_units");
  if (m.database.rows() == 0 || !m.database.allFinite())
    throw InputError::At(file, "database/relative_poses", "a non-empty finite pose database",
                         fmt::format("{} rows", m.database.rows()));
  m.space.translation_scale_per_cm = r.ReadAttrDouble("/database", "translation_scale_per_cm");
  m.space.method = r.ReadAttrString("/database", "nn_method") == "brute_force" ? NnMethod::kBruteForce : NnMethod::kKdTree;
  m.fit_options.encoding = encoding;
  m.fit_options.ridge_lambda = r.ReadAttrDouble("/fit", "ridge_lambda");
  m.fit_options.rcond = r.ReadAttrDouble("/fit", "rcond");
  m.fit_options.robust = ParseRobustLoss(r.ReadAttrString("/fit", "robust"));
  m.fit_summary.num_samples = static_cast<int>(r.ReadAttrInt("/fit", "num_samples"));
  m.fit_summary.num_features = NumFeatures(encoding);
  m.fit_summary.numerical_rank = static_cast<int>(r.ReadAttrInt("/fit", "numerical_rank"));
  m.fit_summary.condition_number = r.ReadAttrDouble("/fit", "condition_number");
  m.fit_summary.fit_s = r.ReadAttrDouble("/fit", "fit_seconds");
  const auto rmse = r.ReadVector<double>("fit/train_rmse", n);
  m.fit_summary.train_rmse = Eigen::Map<const Eigen::VectorXd>(rmse.data(), n);
  m.provenance = r.ReadProvenance();
  return m;
}

}  // namespace handpose::estimation
