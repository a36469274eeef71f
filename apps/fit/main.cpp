// handpose-fit: fits a polynomial encoding (thesis §4.2) to a synchronized session and
// writes a handpose.estimation_model file (docs/estimation.md, docs/data-format.md).
#include <filesystem>
#include <optional>

#include "handpose/cli/app.hpp"
#include "handpose/core/error.hpp"
#include "handpose/core/logging.hpp"
#include "handpose/core/units.hpp"
#include "handpose/estimation/model_file.hpp"
#include "handpose/estimation/session_file.hpp"
#include "handpose/kinematics/hand_model.hpp"

namespace {

struct FitConfig {
  std::string data, out, encoding = "quadratic", robust = "none", hand_model;
  double ridge = 0.0;
  double lifted_value_in = -1.0;
  double translation_scale_per_cm = 0.01;
};

void Run(const FitConfig& c, handpose::cli::RunContext& ctx) {
  using namespace handpose::estimation;
  if (!(c.ridge >= 0)) throw handpose::UsageError("--ridge must be >= 0, got " + std::to_string(c.ridge));
  EncoderFitOptions options;
  options.encoding = ParseEncoding(c.encoding);
  options.ridge_lambda = c.ridge;
  options.robust = ParseRobustLoss(c.robust);
  if (const std::string why = options.Validate(); !why.empty()) throw handpose::UsageError(why);
  std::optional<handpose::kinematics::HandModel> model;
  if (!c.hand_model.empty()) model = handpose::kinematics::HandModel::FromToml(c.hand_model);
  const TrainingSet set = ReadSession(c.data, model ? &*model : nullptr);
  handpose::LogInfo("{}: {} frames, {} DOFs", c.data, set.size(), set.layout.num_dofs());
  PoseSpaceOptions space;
  space.translation_scale_per_cm = c.translation_scale_per_cm;
  EstimationModel fitted = TrainEncodingModel(set, options, c.lifted_value_in, space);
  handpose::LogInfo("{} encoding: {}", c.encoding, fitted.fit_summary.BriefReport());
  fitted.provenance = ctx.MakeProvenance();
  fitted.provenance.AddInput(c.data);
  if (!c.hand_model.empty()) fitted.provenance.AddInput(c.hand_model);
  WriteEstimationModel(c.out, fitted);

  const auto& s = fitted.fit_summary;
  double rmse_deg = 0, rmse_cm = 0;
  int n_ang = 0, n_lin = 0;
  for (int d = 0; d < set.layout.num_dofs(); ++d) {
    if (set.layout.angular[d]) {
      rmse_deg += s.train_rmse[d] * handpose::kDegPerRad;
      ++n_ang;
    } else {
      rmse_cm += s.train_rmse[d];
      ++n_lin;
    }
  }
  auto& j = ctx.summary();
  j["encoding"] = c.encoding;
  j["num_samples"] = s.num_samples;
  j["num_features"] = s.num_features;
  j["numerical_rank"] = s.numerical_rank;
  j["condition_number"] = s.condition_number;
  j["train_rmse_angles_deg_mean"] = n_ang ? rmse_deg / n_ang : 0.0;
  j["train_rmse_translation_cm_mean"] = n_lin ? rmse_cm / n_lin : 0.0;
  j["fit_seconds"] = s.fit_s;
  ctx.AddOutput("model", c.out);
}

}  // namespace

int main(int argc, char** argv) {
  static FitConfig config;
  handpose::cli::CommandSpec spec{
      "handpose-fit", "Fit a polynomial encoding of hand pose from fingertip contacts.",
      "Reads a handpose.session file, fits one linear, quadratic or cubic polynomial of the contact vector u "
      "(fingertips relative to the leftmost contact, inches; lifted fingers at --lifted-value) per DOF with a "
      "rank-revealing minimum-norm least-squares solve (optionally ridge or a robust Ceres refinement), and writes "
      "a handpose.estimation_model file with the coefficients, the fit diagnostics and the labelling pose database.",
      "handpose-fit --data sessions/train.h5 --encoding quadratic --out models/quadratic.h5",
      [](CLI::App& app) {
        app.add_option("--data", config.data, "Training session (handpose.session HDF5)")
            ->required()
            ->check(handpose::cli::ExistingPath());
        app.add_option("--out", config.out, "Output model file (handpose.estimation_model)")->required();
        app.add_option("--encoding", config.encoding, "linear | quadratic | cubic")
            ->capture_default_str()
            ->check(CLI::IsMember({"linear", "quadratic", "cubic"}));
        app.add_option("--ridge", config.ridge, "Ridge lambda (0: minimum-norm least squares)")->capture_default_str();
        app.add_option("--robust", config.robust, "Robust loss: none | huber | cauchy")
            ->capture_default_str()
            ->check(CLI::IsMember({"none", "huber", "cauchy"}));
        app.add_option("--lifted-value", config.lifted_value_in, "Input value (inches) of a lifted finger's x and y")
            ->capture_default_str();
        app.add_option("--translation-scale", config.translation_scale_per_cm,
                       "Labelling pose space: weight of 1 cm of root translation relative to 1 rad")
            ->capture_default_str();
        app.add_option("--hand-model", config.hand_model, "Hand model TOML (wrapping DOFs); default: root_rz/root_rx wrap")
            ->check(handpose::cli::ExistingPath());
      },
      [](handpose::cli::RunContext& ctx) {
        handpose::cli::CheckOutputFile(config.out);
        Run(config, ctx);
      }};
  return handpose::cli::AppMain(argc, argv, spec);
}
