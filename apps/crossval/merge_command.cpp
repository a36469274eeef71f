#include "merge_command.hpp"

#include "handpose/core/error.hpp"
#include "handpose/experiment/merge.hpp"

namespace handpose::crossval {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

struct MergeCli {
  std::vector<std::string> fold_dirs;
  std::string report, run_dir, title, thesis_table;
  bool no_figures = false, allow_incomplete = false;
};

void RunMergeCommand(const MergeCli& cli, cli::RunContext& ctx) {
  experiment::MergeOptions o;
  for (const auto& d : cli.fold_dirs) {
    if (!fs::is_directory(d)) throw InputError::At(d, "", "a fold folder (REPORT/folds/fold-NN-NAME with its DONE marker)", "a file");
    o.fold_dirs.emplace_back(d);
  }
  // The run's folder: given, else the one holding the fold folders (RUN/folds/fold-NN-NAME), else --report.
  if (!cli.run_dir.empty()) {
    o.run_dir = cli.run_dir;
  } else if (!o.fold_dirs.empty()) {
    const fs::path first = fs::absolute(o.fold_dirs.front()).lexically_normal();
    const fs::path up = first.filename() == "folds" ? first.parent_path() : first.parent_path().parent_path();
    o.run_dir = fs::exists(first / "run.json") ? first : up;
  } else {
    o.run_dir = cli.report;
  }
  o.report = cli.report;
  o.allow_incomplete = cli.allow_incomplete;
  o.title = cli.title;
  o.thesis_table = cli.thesis_table;
  o.no_figures = cli.no_figures;
  const json r = experiment::Merge(o);
  ctx.summary()["folds"] = r.contains("folds") ? json(r["folds"].size()) : r["experiment"]["folds"];
  if (r.contains("networks"))
    for (const auto& n : r["networks"]) ctx.summary()["mean_error"][n.get<std::string>()] = r["results"][n.get<std::string>()]["mean_error"];
  ctx.AddOutput("report", (fs::path(cli.report) / "report.md").string());
  ctx.AddOutput("results", (fs::path(cli.report) / "results.json").string());
}

}  // namespace

cli::CommandSpec MergeCommand() {
  static MergeCli cli;
  cli::CommandSpec spec;
  spec.name = "merge";
  spec.summary = "Combine the finished folds of a `grasp` or `estimation` run (--fold K, Slurm arrays) into its report.";
  spec.description =
      "Reads the run's folds.json and run.json (in --run, by default the folder holding the fold folders, else "
      "--report), checks that every planned fold has finished (an error naming each one missing, unless "
      "--allow-incomplete, which the report states in its first line), and writes the report the all-in-one run "
      "writes: the same results.json, report.md, config.toml and the run's provenance.";
  spec.example = "handpose-crossval merge --report reports/table-6.3";
  spec.add_options = [](CLI::App& app) {
    app.add_option("fold_dirs", cli.fold_dirs, "Fold folders (or folders of them); default: the planned ones")->check(cli::ExistingPath());
    cli::PathOption(app.add_option("--report", cli.report, "Output folder")->required());
    cli::PathOption(app.add_option("--run", cli.run_dir, "The run's folder (folds.json, run.json); default: see above"));
    app.add_flag("--allow-incomplete", cli.allow_incomplete, "Merge the finished folds even if some are missing");
    app.add_option("--title", cli.title, "Report title (default: the run's)");
    app.add_option("--thesis-table", cli.thesis_table, "Thesis table to compare with (default: the run's)");
    app.add_flag("--no-figures", cli.no_figures, "Tables and results.json only (no gnuplot needed)");
  };
  spec.run = [](cli::RunContext& ctx) { RunMergeCommand(cli, ctx); };
  return spec;
}

}  // namespace handpose::crossval
