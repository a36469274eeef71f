#include "estimation_command.hpp"

#include "handpose/core/error.hpp"
#include "handpose/experiment/estimation.hpp"
#include "options.hpp"

namespace handpose::crossval {
namespace {

using nlohmann::json;

struct EstimationCli {
  experiment::EstimationOptions options;
  std::string fold;
  SubmitCli submit;
};

// The --json summary: per method the four headline means and the timing, and the findings.
void Summarise(const json& r, const std::vector<std::string>& methods, json* summary) {
  (*summary)["evaluated_frames"] = r["experiment"]["evaluated_frames"];
  (*summary)["folds"] = r["experiment"]["folds"];
  const auto mean = [&](const std::string& m, const char* mode, const char* metric) {
    const json& v = r[m][mode][metric]["mean"];
    return v.is_number() ? v.get<double>() : 0.0;
  };
  for (const auto& m : methods) {
    if (!r.contains(m)) continue;
    (*summary)["methods"][m] = {{"labels_given_joint_angle_deg_mean", mean(m, "labels_given", "joint_angle_deg")},
                                {"labels_given_wrist_cm_mean", mean(m, "labels_given", "wrist_distance_cm")},
                                {"labels_estimated_joint_angle_deg_mean", mean(m, "labels_estimated", "joint_angle_deg")},
                                {"labels_estimated_wrist_cm_mean", mean(m, "labels_estimated", "wrist_distance_cm")},
                                {"time_per_pose_ms", r[m]["labels_given"]["time_per_pose_ms"]["median"]}};
  }
  for (const auto& f : r["findings"]) (*summary)["findings"].push_back({{"finding", f["finding"]}, {"reproduced", f["reproduced"]}});
}

void RunEstimationCommand(EstimationCli& cli, cli::RunContext& ctx) {
  experiment::EstimationOptions o = cli.options;
  TakeContext(ctx, &o);
  cli::CheckOutputFolder(o.report, "--report");
  if (!cli.submit.submit.empty()) {
    if (!cli.fold.empty()) throw UsageError("--submit runs every fold as an array task: drop --fold");
    Submit(cli.submit, experiment::PlanEstimation(o), ctx);
    return;
  }
  if (!cli.fold.empty()) {
    const experiment::PlannedFold f = experiment::RunEstimationFold(o, cli.fold);
    ctx.summary()["fold"] = f.index;
    ctx.summary()["fold_name"] = f.name;
    ctx.AddOutput("fold", f.dir.string());
    return;
  }
  const json r = experiment::RunEstimation(o);
  Summarise(r, o.methods, &ctx.summary());
  ctx.AddOutput("report", (o.report / "report.md").string());
  ctx.AddOutput("results", (o.report / "results.json").string());
}

}  // namespace

cli::CommandSpec EstimationCommand() {
  static EstimationCli cli;
  cli::CommandSpec spec;
  spec.name = "estimation";
  spec.summary = "Compare the encodings and baselines of thesis chapter 4.";
  spec.description =
      "Trains linear, quadratic and cubic encodings, the nearest-neighbour baseline, PCB IK and a Ceres synergy IK "
      "on --train, evaluates them on --test (one fold) or leave-one-trial-out with --loto (one fold per trial) with "
      "true and estimated finger labels, and writes Tables 4.1-4.3, Figures 4.3 and 4.6, a smoothness table and "
      "figure, results.json and report.md (with the thesis's numbers side by side) into --report. Folds run as in "
      "`grasp`: --fold K | env, --jobs N, then `handpose-crossval merge --report REPORT`.";
  spec.example = "handpose-crossval estimation --train sessions/train.h5 --test sessions/test.h5 --report reports/estimation";
  spec.add_options = [](CLI::App& app) {
    AddEstimationOptions(app, &cli.options);
    AddFoldOptions(app, &cli.fold, &cli.options.jobs);
    AddSubmitOptions(app, &cli.submit);
  };
  spec.run = [](cli::RunContext& ctx) { RunEstimationCommand(cli, ctx); };
  return spec;
}

}  // namespace handpose::crossval
