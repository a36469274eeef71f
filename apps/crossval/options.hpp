// The options of `grasp` and `estimation`, shared with `plan grasp|estimation` (same options,
// so that a plan is the run's plan), and the run context every experiment takes over.
#pragma once

#include <string>

#include "handpose/cli/app.hpp"
#include "handpose/experiment/estimation.hpp"
#include "handpose/experiment/grasp.hpp"

namespace handpose::crossval {

void AddGraspOptions(CLI::App& app, experiment::GraspOptions* o, bool* no_figures);
void AddEstimationOptions(CLI::App& app, experiment::EstimationOptions* o);
// --fold K | env, and --jobs (not for plan).
void AddFoldOptions(CLI::App& app, std::string* fold, int* jobs);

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
