// `handpose-crossval merge FOLD_DIRS... --report DIR`: combines finished fold folders of
// `handpose-crossval grasp` (run with --fold K, e.g. as a SLURM array) into one report.
#pragma once

#include "handpose/cli/app.hpp"

namespace handpose::crossval {

cli::CommandSpec MergeCommand();

}  // namespace handpose::crossval
