// The one command-line layer every handpose-* tool uses (docs/cli.md).
// A tool is a CommandSpec (or a list of them, for tools with subcommands such
// as `handpose-synth estimation|grasp`); AppMain parses, loads --config,
// sets up logging/progress/threads/signals, runs, prints the --json summary and
// maps errors to exit codes: 0 ok, 1 runtime error, 2 usage/config error,
// 130 interrupted.
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "handpose/core/provenance.hpp"

namespace handpose::cli {

struct CommonOptions {
  std::string config_path;     // --config FILE.toml
  bool json = false;           // --json: one JSON object on stdout at the end
  std::uint64_t seed = 1;      // --seed
  int threads = 1;             // --threads (intra-process thread budget; $SLURM_CPUS_PER_TASK in a Slurm task)
  std::string log_level = "info";
  bool quiet = false;          // --quiet: warnings and errors only, no progress
};

// What a running command sees: the common options, the merged configuration
// and a JSON summary it fills in.
class RunContext {
 public:
  const CommonOptions& common() const { return common_; }
  const std::string& tool() const { return tool_; }          // "handpose-synth estimation"
  const std::string& config_toml() const { return config_toml_; }
  const std::string& command_line() const { return command_line_; }
  nlohmann::json& summary() { return summary_; }
  // Records an output path in summary["outputs"][key].
  void AddOutput(const std::string& key, const std::string& path);
  // Provenance with tool, version, commit, merged config, seed and command line
  // filled in; the caller adds the inputs it read.
  Provenance MakeProvenance() const;

 private:
  friend class AppRunner;
  CommonOptions common_;
  std::string tool_, config_toml_, command_line_;
  nlohmann::json summary_ = nlohmann::json::object();
};

struct CommandSpec {
  std::string name;          // tool name, or subcommand name inside a multi-command tool
  std::string summary;       // one line
  std::string description;   // a paragraph for --help
  std::string example;       // a copy-pasteable invocation shown in --help
  std::function<void(CLI::App&)> add_options;
  std::function<void(RunContext&)> run;
};

int AppMain(int argc, char** argv, const CommandSpec& command);
int AppMain(int argc, char** argv, const std::string& tool, const std::string& description,
            const std::vector<CommandSpec>& subcommands);

// Helpers for options: an existing file / an output path whose folder can be created.
CLI::Validator ExistingPath();
// Marks a file or folder option: a relative path in a --config file is taken relative to
// that file's folder (not the working directory), so a config works from anywhere.
CLI::Option* PathOption(CLI::Option* option);
bool IsPathOption(const CLI::Option& option);

// Checks an output path before any work starts, so a long run does not end in
// "cannot write": an output FILE must not be a directory and the folder it goes
// into (or its nearest existing ancestor, when the folders are still to be
// created) must be a directory this process can create files in; an output
// FOLDER must be a directory if it exists, with the same test. Throws
// UsageError (exit 2) for a path of the wrong kind, IoError (exit 1) where
// nothing can be created, naming `option`, the path and the reason.
void CheckOutputFile(const std::filesystem::path& path, const std::string& option = "--out");
void CheckOutputFolder(const std::filesystem::path& path, const std::string& option = "--out");

}  // namespace handpose::cli
