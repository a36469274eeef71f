// The options of `grasp` and `estimation`, shared with `plan grasp|estimation` (same options,
// so that a plan is the run's plan), and the run context every experiment takes over.
#pragma once

#include <string>

#include "handpose/cli/app.hpp"
#include "handpose/experiment/estimation.hpp"
#include "handpose/experiment/grasp.hpp"
#include "handpose/experiment/slurm.hpp"

namespace handpose::crossval {

void AddGraspOptions(CLI::App& app, experiment::GraspOptions* o, bool* no_figures);
void AddEstimationOptions(CLI::App& app, experiment::EstimationOptions* o);
// --fold K | env, and --jobs (not for plan).
void AddFoldOptions(CLI::App& app, std::string* fold, int* jobs);

// --submit slurm and the sbatch options (docs/slurm.md).
struct SubmitCli {
  std::string submit;  // "" (run here) | "slurm"
  experiment::SlurmOptions slurm;
};
void AddSubmitOptions(CLI::App& app, SubmitCli* s);
// Submits the planned run, fills the --json summary and prints the job ids (or, with
// --dry-run, the sbatch commands) unless --json.
void Submit(const SubmitCli& s, const experiment::Plan& plan, cli::RunContext& ctx);

// Seed, threads, progress, tool name, configuration and command line from the context.
template <typename Options>
void TakeContext(const cli::RunContext& ctx, Options* o) {
  o->seed = ctx.common().seed;
  o->threads = ctx.common().threads;
  o->tool = ctx.tool();
  o->config_toml = ctx.config_toml();
  o->command_line = ctx.command_line();
  o->argv = experiment::OwnArgv();
}

}  // namespace handpose::crossval
