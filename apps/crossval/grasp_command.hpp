// `handpose-crossval grasp`: cross-validated grasp prediction (thesis §6.6-6.8, §7.3, §8.2):
// per fold, trains each requested network on the training trials and predicts the held-out
// ones; folds run in-process, as parallel child processes (--jobs) or one at a time (--fold K,
// SLURM arrays), each into its own folder with a DONE marker; then writes the report.
#pragma once

#include "handpose/cli/app.hpp"

namespace handpose::crossval {

cli::CommandSpec GraspCommand();

}  // namespace handpose::crossval
