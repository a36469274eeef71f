#include "plan_command.hpp"

#include <cstdio>

#include <fmt/format.h>

#include "handpose/core/error.hpp"
#include "options.hpp"

namespace handpose::crossval {
namespace {

struct PlanCli {
  experiment::GraspOptions grasp;
  experiment::EstimationOptions estimation;
  bool no_figures = false;
  CLI::App* grasp_app = nullptr;
  CLI::App* estimation_app = nullptr;
};

void RunPlanCommand(PlanCli& cli, cli::RunContext& ctx) {
  experiment::Plan plan;
  if (cli.grasp_app->parsed()) {
    experiment::GraspOptions o = cli.grasp;
    TakeContext(ctx, &o);
    o.tool = "handpose-crossval grasp";  // the run planned, as its fold processes name it
    o.figures = !cli.no_figures;
    o.config_toml = experiment::PlannedRunConfigToml(o.config_toml, "grasp");
    plan = experiment::PlanGrasp(o);
  } else if (cli.estimation_app->parsed()) {
    experiment::EstimationOptions o = cli.estimation;
    TakeContext(ctx, &o);
    o.tool = "handpose-crossval estimation";
    o.config_toml = experiment::PlannedRunConfigToml(o.config_toml, "estimation");
    plan = experiment::PlanEstimation(o);
  } else {
    throw UsageError("plan: name the experiment: plan grasp ... or plan estimation ...");
  }
  ctx.summary()["plan"] = plan.ToJson();
  ctx.summary()["num_folds"] = plan.folds.size();
  ctx.AddOutput("folds", (plan.report_dir / "folds.json").string());
  if (!ctx.common().json) {
    std::printf("%zu folds:", plan.folds.size());
    for (const auto& f : plan.folds) std::printf(" %s", f.name.c_str());
    std::printf("\n");
  }
}

}  // namespace

cli::CommandSpec PlanCommand() {
  static PlanCli cli;
  cli::CommandSpec spec;
  spec.name = "plan";
  spec.summary = "Write REPORT/folds.json of a grasp or estimation run and list its folds; runs nothing.";
  spec.description =
      "Takes the options of `grasp` or `estimation` (plan grasp ... | plan estimation ...), makes the folds that run "
      "would make, writes REPORT/folds.json and REPORT/run.json and prints the number of folds and their names; "
      "--json adds the command of one fold (--fold env, for a Slurm array over indices 0..N-1) and of the merge.";
  spec.example = "handpose-crossval plan grasp --config experiments/configs/table-6.3.toml --data samples.h5 --report reports/table-6.3 --json";
  spec.add_options = [](CLI::App& app) {
    app.require_subcommand(1);
    cli.grasp_app = app.add_subcommand("grasp", "Plan a `handpose-crossval grasp` run (same options)");
    cli.grasp_app->fallthrough();
    AddGraspOptions(*cli.grasp_app, &cli.grasp, &cli.no_figures);
    cli.estimation_app = app.add_subcommand("estimation", "Plan a `handpose-crossval estimation` run (same options)");
    cli.estimation_app->fallthrough();
    AddEstimationOptions(*cli.estimation_app, &cli.estimation);
  };
  spec.run = [](cli::RunContext& ctx) { RunPlanCommand(cli, ctx); };
  return spec;
}

}  // namespace handpose::crossval
