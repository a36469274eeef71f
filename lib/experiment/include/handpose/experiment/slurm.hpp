// Running a cross-validation as a Slurm job array: one array task per planned fold
// (the fold command carries `--fold env`, so each task reads its index from
// $SLURM_ARRAY_TASK_ID), then a merge job that starts only when every task has
// succeeded (afterok). The scripts are plain sbatch files under DIR/slurm/, so a
// user can read them, resubmit one index by hand and see every log (docs/slurm.md).
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace handpose::experiment {

struct SlurmOptions {
  std::string partition;   // --partition; empty: the cluster's default partition
  std::string time;        // --time per fold task (and for the merge), e.g. "04:00:00"
  int cpus_per_task = 1;   // --cpus-per-task; inside the task it is the --threads default
  std::string mem;         // --mem per task, e.g. "8G"; empty: the cluster's default
  std::string account;     // --account
  // Further sbatch options, one per entry, each starting with '-' ("--qos=high").
  // --array, --dependency, --output, --error, --chdir and --open-mode are handpose's.
  std::vector<std::string> sbatch_args;
  std::string job_name;    // empty: "handpose-" + DIR's folder name
  bool dry_run = false;    // write the scripts, return the commands, submit nothing
  std::string sbatch = "sbatch";  // program name (looked up in $PATH) or path
};

struct SlurmScripts {
  std::filesystem::path folds;  // DIR/slurm/folds.sbatch (array 0..N-1)
  std::filesystem::path merge;  // DIR/slurm/merge.sbatch
  std::filesystem::path logs;   // DIR/slurm/logs: fold-NN.out per task, merge.out
  int fold_count = 0;
};

struct SlurmSubmission {
  SlurmScripts scripts;
  std::vector<std::string> folds_command;  // argv of the array submission
  // argv of the merge submission; in a dry run its dependency reads
  // "afterok:$folds_job" (the shell variable set by shell_commands' first line).
  std::vector<std::string> merge_command;
  // Both submissions as two lines of copy-pasteable bash.
  std::string shell_commands;
  std::string folds_job_id;  // empty in a dry run
  std::string merge_job_id;  // empty in a dry run
};

// Writes DIR/slurm/folds.sbatch and merge.sbatch (temp file + rename each). The jobs
// run in the current working directory, as they would have run here.
// `fold_command` must contain `--fold env`, and neither command `--submit` (each task
// would queue the array again). Throws UsageError for an empty plan or command, those,
// or an option that cannot go into an #SBATCH line (newline, '"' or '\\'); IoError when
// a file cannot be written.
SlurmScripts WriteSlurmScripts(const std::filesystem::path& out_dir,
                               const std::vector<std::string>& fold_names,
                               const std::vector<std::string>& fold_command,
                               const std::vector<std::string>& merge_command,
                               const SlurmOptions& options);

// Submits the array (only the indices in `array_indices` when not empty, e.g. "2" or
// "1,4-5": resubmitting folds that failed or were cancelled), then the merge with
// --dependency=afterok:<array job>. UsageError when sbatch is not found;
// IoError carrying sbatch's stderr when a submission fails.
SlurmSubmission SubmitSlurmScripts(const SlurmScripts& scripts, const SlurmOptions& options,
                                   const std::string& array_indices = "");

// WriteSlurmScripts, then SubmitSlurmScripts (or, with dry_run, only the commands).
SlurmSubmission SubmitToSlurm(const std::filesystem::path& out_dir,
                              const std::vector<std::string>& fold_names,
                              const std::vector<std::string>& fold_command,
                              const std::vector<std::string>& merge_command,
                              const SlurmOptions& options);

struct Plan;  // experiment/plan.hpp

// `--submit slurm` for a planned run (PlanGrasp, PlanEstimation): its folds, fold command
// and merge command. UsageError when the plan has no fold command (a co-clustered task run
// plans its second pass only after the first: run it as one job with --jobs instead).
SlurmSubmission SubmitPlanToSlurm(const Plan& plan, const SlurmOptions& options);

// Inside a Slurm task: $SLURM_CPUS_PER_TASK, the default for --threads; nullopt when
// unset (not in a Slurm job). ConfigError when set but not an integer in 1..4096.
std::optional<int> SlurmCpusPerTask();

// `--fold env`: the fold index from $SLURM_ARRAY_TASK_ID, checked against the plan's
// fold_count. UsageError when unset (not an array task) or outside 0..fold_count-1.
int SlurmArrayFoldIndex(int fold_count);

// One word for bash: unchanged when it is made of safe characters only, otherwise in
// single quotes (a ' inside becomes '\'').
std::string ShellQuote(std::string_view word);
std::string ShellJoin(const std::vector<std::string>& argv);

}  // namespace handpose::experiment
