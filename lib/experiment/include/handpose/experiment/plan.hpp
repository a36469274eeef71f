// What every cross-validation experiment shares: the plan (which folds, where each writes,
// which command runs one and which merges them), the run record (config, provenance and
// report options of the run, so that a merge writes the all-in-one run's report), fold
// selection (--fold K | env), the thread default inside a Slurm task, a per-fold log file
// and the pool of fold processes behind --jobs.
//
// On disk, REPORT/ holds folds.json (the folds), run.json (the run record) and
// folds/fold-NN-NAME/ per fold, finished when its DONE marker exists.
#pragma once

#include <cstdio>
#include <filesystem>
#include <functional>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>
#include "handpose/io/formats.hpp"

namespace handpose::experiment {

using io::kRunRecordFormat;
using io::kRunRecordVersion;

struct PlannedFold {
  int index = 0;
  std::string name;             // the held-out group: "s1", "o2", "trial-3", "test"
  std::filesystem::path dir;    // REPORT/folds/fold-NN-NAME
};

// Everything a scheduler needs to run the folds and then the merge (scripts/slurm-local,
// --submit slurm): fold_command runs the fold named by $SLURM_ARRAY_TASK_ID ("--fold env").
struct Plan {
  std::string experiment;  // "grasp" | "estimation"
  std::filesystem::path report_dir;
  std::vector<PlannedFold> folds;
  std::vector<std::string> fold_command;   // argv; contains "--fold env"
  std::vector<std::string> merge_command;  // argv: TOOL merge --report REPORT
  nlohmann::json ToJson() const;           // {experiment, report, folds[{index, name, dir}], commands}
};

// The run as the user asked for it, recorded once by whichever process plans first.
struct RunRecord {
  std::string experiment;
  std::string config_toml;  // the run's options, without the per-process ones (fold, jobs, threads, ...)
  nlohmann::json provenance = nlohmann::json::object();  // seed, inputs + sha256, tool version
  nlohmann::json report = nlohmann::json::object();      // the experiment's report options
  nlohmann::json ToJson() const;
  static RunRecord FromJson(const nlohmann::json& j, const std::string& source);
};

std::filesystem::path FoldDir(const std::filesystem::path& report_dir, int index, const std::string& name);
std::string SafeName(const std::string& s);

// REPORT/run.json: written when absent. When it records another run (other options or
// inputs), whose folds would not fit this run's: kRefuse throws ConfigError naming the
// differing part (fold processes of an array, plan); kReplace (a run doing every fold, as
// experiments/run-all at another SCALE) removes the other run's folds.json, run.json and
// folds/ with a warning and starts afresh.
enum class OtherRun { kRefuse, kReplace };
void WriteOrCheckRunRecord(const std::filesystem::path& report_dir, const RunRecord& record, OtherRun other = OtherRun::kRefuse);
RunRecord ReadRunRecord(const std::filesystem::path& report_dir);

// The recorded config of a run: the tool's options and the experiment's table (`grasp`,
// `estimation`), without the per-process options (they do not change the numbers or only
// say which part of the run a process does) and the other subcommands' tables.
std::string RunConfigToml(const std::string& config_toml, const std::string& experiment);
// `plan grasp` holds its options in [plan.grasp]: as the planned `grasp` run would hold them.
std::string PlannedRunConfigToml(const std::string& plan_config_toml, const std::string& experiment);

// --fold: "" (-1: every fold), an index, or "env" ($SLURM_ARRAY_TASK_ID, else $HANDPOSE_FOLD).
int SelectFold(const std::string& fold, std::size_t num_folds);

// Names of the planned folds whose folder has no DONE marker.
std::vector<std::string> MissingFolds(const Plan& plan);

// Our own argv (Linux /proc/self/cmdline).
std::vector<std::string> OwnArgv();
// `argv` without the options in `drop` (with their values; flags in `drop_flags`), then `set`
// appended (an empty value: a flag).
std::vector<std::string> EditArgv(const std::vector<std::string>& argv, const std::vector<std::string>& drop,
                                  const std::vector<std::string>& drop_flags,
                                  const std::vector<std::pair<std::string, std::string>>& set);

// Options of a run's command line that say which part a process does; dropped from child
// and Slurm command lines.
const std::vector<std::string>& PerProcessOptions();
const std::vector<std::string>& PerProcessFlags();

// Runs `argv_for(fold)` as child processes (with $HANDPOSE_CROSSVAL_CHILD=1: they do not
// check the run record their parent wrote), at most `jobs` at a time; a failing child stops
// new starts and throws Error naming the fold and its exit status after the others end.
void RunFoldProcesses(const std::vector<int>& folds, int jobs,
                      const std::function<std::vector<std::string>(int)>& argv_for);

// Copies everything this process writes to stderr (the log) into `path` as well, until
// destroyed: each fold keeps its own log.txt, also when folds run in one process.
class LogTee {
 public:
  explicit LogTee(const std::filesystem::path& path);
  ~LogTee();
  LogTee(const LogTee&) = delete;
  LogTee& operator=(const LogTee&) = delete;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace handpose::experiment
