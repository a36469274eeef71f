#include "merge_command.hpp"

#include <algorithm>
#include <set>

#include <fmt/format.h>

#include "grasp_report_options.hpp"
#include "handpose/core/error.hpp"
#include "handpose/core/logging.hpp"
#include "handpose/eval/fold_output.hpp"
#include "handpose/eval/grasp_report.hpp"

namespace handpose::crossval {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

struct MergeConfig {
  std::vector<std::string> fold_dirs;
  std::string report, title, thesis_table;
  bool no_figures = false;
};

void Run(const MergeConfig& cfg, cli::RunContext& ctx) {
  std::vector<eval::FoldOutput> folds;
  std::set<int> seen;
  for (const auto& d : cfg.fold_dirs) {
    // A folder of fold folders (REPORT/folds) is accepted too.
    std::vector<fs::path> dirs;
    if (!eval::FoldComplete(d) && fs::is_directory(d) && !fs::exists(fs::path(d) / "fold.json")) {
      for (const auto& e : fs::directory_iterator(d))
        if (e.is_directory()) dirs.push_back(e.path());
      std::sort(dirs.begin(), dirs.end());
    } else {
      dirs.push_back(d);
    }
    for (const auto& dir : dirs) {
      folds.push_back(eval::ReadFoldOutput(dir));
      if (!seen.insert(folds.back().index).second)
        throw InputError::At(dir.string(), "fold.json", "each fold index once", fmt::format("fold {} twice", folds.back().index));
    }
  }
  if (folds.empty()) throw UsageError("merge: no fold folders given");
  eval::GraspReportOptions o = ReportOptionsFromJson(folds.front().info.value("report", json::object()));
  if (!cfg.title.empty()) o.title = cfg.title;
  if (!cfg.thesis_table.empty()) o.thesis_table = cfg.thesis_table;
  if (cfg.no_figures) o.figures = false;
  o.config_toml = ctx.config_toml();
  Provenance prov = ctx.MakeProvenance();
  o.provenance = prov.ToJson();
  o.provenance["fold_dirs"] = cfg.fold_dirs;
  std::sort(folds.begin(), folds.end(), [](const auto& a, const auto& b) { return a.index < b.index; });
  const json r = eval::WriteGraspReport(folds, o, cfg.report);
  LogInfo("merged {} folds into {}", folds.size(), cfg.report);
  ctx.summary()["folds"] = folds.size();
  for (const auto& n : r["networks"])
    ctx.summary()["mean_error"][n.get<std::string>()] = r["results"][n.get<std::string>()]["mean_error"];
  ctx.AddOutput("report", (fs::path(cfg.report) / "report.md").string());
  ctx.AddOutput("results", (fs::path(cfg.report) / "results.json").string());
}

}  // namespace

cli::CommandSpec MergeCommand() {
  static MergeConfig cfg;
  cli::CommandSpec spec;
  spec.name = "merge";
  spec.summary = "Combine finished fold folders of `grasp --fold K` into one report.";
  spec.description =
      "Reads each FOLD_DIR (REPORT/folds/fold-NN-NAME with its DONE marker, or a folder of them), checks that they "
      "share networks and classes and that no fold index repeats, and writes the same report a single run writes.";
  spec.example = "handpose-crossval merge reports/table-6.3/folds/fold-* --report reports/table-6.3";
  spec.add_options = [](CLI::App& app) {
    app.add_option("fold_dirs", cfg.fold_dirs, "Fold folders (or folders of them)")->required()->check(cli::ExistingPath());
    app.add_option("--report", cfg.report, "Output folder")->required();
    app.add_option("--title", cfg.title, "Report title (default: the folds' own)");
    app.add_option("--thesis-table", cfg.thesis_table, "Thesis table to compare with (default: the folds' own)");
    app.add_flag("--no-figures", cfg.no_figures, "Tables and results.json only (no gnuplot needed)");
  };
  spec.run = [](cli::RunContext& ctx) { Run(cfg, ctx); };
  return spec;
}

}  // namespace handpose::crossval
