// `handpose-crossval plan grasp|estimation ...`: the same options as the experiment; writes
// REPORT/folds.json and REPORT/run.json and prints the folds (--json: with the fold and merge
// commands a scheduler runs), so that an array can be sized without running anything.
#pragma once

#include "handpose/cli/app.hpp"

namespace handpose::crossval {

cli::CommandSpec PlanCommand();

}  // namespace handpose::crossval
