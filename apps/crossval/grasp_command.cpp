#include "grasp_command.hpp"

#include "handpose/core/error.hpp"
#include "handpose/experiment/grasp.hpp"
#include "options.hpp"

namespace handpose::crossval {
namespace {

struct GraspCli {
  experiment::GraspOptions options;
  std::string fold;
  SubmitCli submit;
  bool no_figures = false;
};

void RunGraspCommand(GraspCli& cli, cli::RunContext& ctx) {
  experiment::GraspOptions o = cli.options;
  TakeContext(ctx, &o);
  cli::CheckOutputFolder(o.report, "--report");
  o.figures = !cli.no_figures;
  o.show_progress = !ctx.common().quiet;
  if (!cli.submit.submit.empty()) {
    if (!cli.fold.empty()) throw UsageError("--submit runs every fold as an array task: drop --fold");
    Submit(cli.submit, experiment::PlanGrasp(o), ctx);
    return;
  }
  if (!cli.fold.empty()) {
    const experiment::PlannedFold f = experiment::RunGraspFold(o, cli.fold);
    ctx.summary()["fold"] = f.index;
    ctx.summary()["fold_name"] = f.name;
    ctx.AddOutput("fold", f.dir.string());
    return;
  }
  const nlohmann::json r = experiment::RunGrasp(o);
  for (const auto& [key, value] : r["summary"].items()) ctx.summary()[key] = value;
  ctx.summary()["data"] = o.data;
  ctx.summary()["folds"] = r["folds"].size();
  ctx.summary()["chance_error"] = r["chance_error"];
  for (const auto& n : o.networks) {
    ctx.summary()["mean_error"][n] = r["results"][n]["mean_error"];
    ctx.summary()["mean_grasp_error"][n] = r["results"][n]["mean_grasp_error"];
  }
  ctx.AddOutput("report", (o.report / "report.md").string());
  ctx.AddOutput("results", (o.report / "results.json").string());
}

}  // namespace

cli::CommandSpec GraspCommand() {
  static GraspCli cli;
  cli::CommandSpec spec;
  spec.name = "grasp";
  spec.summary = "Cross-validated grasp prediction (thesis Tables 6.2-6.5, 7.2; Figs. 6.15-6.18, 8.3).";
  spec.description =
      "Splits the samples by whole trials (leave one object / subject / trial out, or k folds), trains every "
      "network of --networks on each fold's training trials and predicts its test trials. Each fold writes "
      "REPORT/folds/fold-NN-NAME/ (with log.txt) and a DONE marker; finished folds are skipped and an interrupted "
      "fold resumes when the same command runs again. --fold K (or --fold env: $SLURM_ARRAY_TASK_ID) runs one "
      "fold only, `handpose-crossval merge --report REPORT` then writes the report; --jobs N runs folds as N child "
      "processes with --threads split between them; --submit slurm queues the folds as a job array and the merge "
      "after them (docs/slurm.md). `handpose-crossval plan grasp` (same options) lists the folds. "
      "Task experiment: --min-class-frames 75 --cocluster-groups 4 (thesis §6.8.2). Network 'centroid' is a "
      "non-neural nearest-centroid baseline that needs no libtorch.";
  spec.example =
      "handpose-crossval grasp --data datasets/generated/bottles/samples.h5 --split object --networks hand,gaze,combined "
      "--epochs 40 --report reports/table-6.2 --thesis-table 6.2";
  spec.add_options = [](CLI::App& app) {
    AddGraspOptions(app, &cli.options, &cli.no_figures);
    AddFoldOptions(app, &cli.fold, &cli.options.jobs);
    AddSubmitOptions(app, &cli.submit);
  };
  spec.run = [](cli::RunContext& ctx) { RunGraspCommand(cli, ctx); };
  return spec;
}

}  // namespace handpose::crossval
