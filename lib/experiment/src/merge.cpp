#include "handpose/experiment/merge.hpp"

#include <algorithm>
#include <map>

#include <fmt/format.h>
#include <fmt/ranges.h>

#include "handpose/core/atomic_file.hpp"
#include "handpose/core/error.hpp"
#include "handpose/core/logging.hpp"
#include "handpose/eval/fold_output.hpp"
#include "handpose/eval/grasp_report.hpp"
#include "handpose/eval/splits.hpp"
#include "handpose/experiment/plan.hpp"
#include "estimation_internal.hpp"
#include "grasp_internal.hpp"

namespace handpose::experiment {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

// The index a fold folder says it has (fold.json), or -1 for a folder that is not one.
int FoldIndexOf(const fs::path& dir) {
  const fs::path file = dir / "fold.json";
  if (!fs::exists(file)) return -1;
  try {
    return json::parse(ReadFile(file)).at("index").get<int>();
  } catch (const json::exception& e) {
    throw InputError::At(file.string(), "index", "a fold index", e.what());
  }
}

// Planned index -> the folder to read: the planned folders, or those given (a fold folder
// or a folder of them), each matched to the plan by its index and name.
std::map<int, fs::path> FoldFolders(const MergeOptions& o, const std::vector<PlannedFold>& planned) {
  std::map<int, fs::path> out;
  if (o.fold_dirs.empty()) {
    for (const auto& f : planned) out[f.index] = f.dir;
    return out;
  }
  std::vector<fs::path> dirs;
  for (const auto& d : o.fold_dirs) {
    if (!fs::exists(d)) throw InputError::At(d.string(), "", "a fold folder", "no such folder");
    if (!fs::exists(d / "fold.json") && !eval::FoldComplete(d) && fs::is_directory(d)) {
      std::vector<fs::path> inner;
      for (const auto& e : fs::directory_iterator(d))
        if (e.is_directory()) inner.push_back(e.path());
      std::sort(inner.begin(), inner.end());
      dirs.insert(dirs.end(), inner.begin(), inner.end());
    } else {
      dirs.push_back(d);
    }
  }
  for (const auto& dir : dirs) {
    const int index = FoldIndexOf(dir);
    if (index < 0) continue;  // unfinished before fold.json: reported as missing below
    if (index >= static_cast<int>(planned.size()))
      throw InputError::At((dir / "fold.json").string(), "index", fmt::format("a planned fold 0..{}", planned.size() - 1), std::to_string(index));
    if (!out.emplace(index, dir).second)
      throw InputError::At(dir.string(), "fold.json", "each fold index once", fmt::format("fold {} twice", index));
  }
  return out;
}

std::vector<PlannedFold> PlannedFolds(const fs::path& run_dir, const RunRecord& record) {
  std::vector<PlannedFold> planned;
  const fs::path file = run_dir / "folds.json";
  if (!fs::exists(file)) throw InputError::At(file.string(), "", "the fold plan of the run", "no such file");
  if (record.experiment == "grasp") {
    const eval::FoldPlan plan = eval::ReadFoldPlan(file);
    for (std::size_t k = 0; k < plan.folds.size(); ++k)
      planned.push_back({static_cast<int>(k), plan.folds[k].name, FoldDir(run_dir, static_cast<int>(k), plan.folds[k].name)});
  } else if (record.experiment == "estimation") {
    for (const auto& f : internal::ReadEstimationPlan(file).folds)
      planned.push_back({f.index, f.name, FoldDir(run_dir, f.index, f.name)});
  } else {
    throw InputError::At((run_dir / "run.json").string(), "experiment", "grasp or estimation", record.experiment);
  }
  return planned;
}

void PrependLine(const fs::path& file, const std::string& line) {
  WriteFileAtomic(file, line + "\n\n" + ReadFile(file));
}

}  // namespace

std::vector<std::string> PlannedFoldNames(const fs::path& run_dir) {
  std::vector<std::string> names;
  for (const auto& f : PlannedFolds(run_dir, ReadRunRecord(run_dir))) names.push_back(f.name);
  return names;
}

json Merge(const MergeOptions& o) {
  if (o.run_dir.empty()) throw UsageError("merge: the run's folder (with folds.json and run.json) is needed");
  const RunRecord record = ReadRunRecord(o.run_dir);
  const std::vector<PlannedFold> planned = PlannedFolds(o.run_dir, record);
  const std::map<int, fs::path> folders = FoldFolders(o, planned);
  std::vector<std::string> missing;
  std::vector<std::pair<PlannedFold, fs::path>> finished;
  for (const auto& f : planned) {
    const auto it = folders.find(f.index);
    if (it == folders.end() || !eval::FoldComplete(it->second)) {
      missing.push_back(fmt::format("{} ({})", f.name, (it == folders.end() ? f.dir : it->second).string()));
      continue;
    }
    finished.push_back({f, it->second});
  }
  if (!missing.empty() && !o.allow_incomplete)
    throw InputError(fmt::format("merge {}: {} of {} planned folds missing or unfinished (no DONE marker): {}; run them (the same "
                                 "command with --fold K) or pass --allow-incomplete",
                                 o.run_dir.string(), missing.size(), planned.size(), fmt::join(missing, ", ")));
  if (finished.empty()) throw InputError(fmt::format("merge {}: no finished fold", o.run_dir.string()));
  const fs::path report = o.report.empty() ? o.run_dir : o.report;
  const std::string incomplete =
      missing.empty() ? ""
                      : fmt::format("**Incomplete report (--allow-incomplete): {} of {} planned folds merged; missing: {}.**",
                                    finished.size(), planned.size(), fmt::join(missing, ", "));

  json r;
  if (record.experiment == "grasp") {
    std::vector<eval::FoldOutput> folds;
    for (const auto& [f, dir] : finished) {
      folds.push_back(eval::ReadFoldOutput(dir));
      if (folds.back().index != f.index || folds.back().name != f.name)
        throw InputError::At((dir / "fold.json").string(), "name, index", fmt::format("planned fold {} '{}'", f.index, f.name),
                             fmt::format("fold {} '{}'", folds.back().index, folds.back().name));
    }
    eval::GraspReportOptions ro = internal::ReportOptionsFromJson(record.report);
    ro.config_toml = record.config_toml;
    ro.provenance = record.provenance;
    if (!o.title.empty()) ro.title = o.title;
    if (!o.thesis_table.empty()) ro.thesis_table = o.thesis_table;
    if (o.no_figures) ro.figures = false;
    if (!missing.empty()) ro.extra["incomplete"] = {{"merged_folds", finished.size()}, {"planned_folds", planned.size()}, {"missing", missing}};
    r = eval::WriteGraspReport(folds, ro, report);
  } else {
    std::vector<fs::path> dirs;
    for (const auto& [f, dir] : finished) dirs.push_back(dir);
    r = internal::MergeEstimation(record, internal::ReadEstimationPlan(o.run_dir / "folds.json"), dirs, missing, report);
  }
  if (!incomplete.empty()) PrependLine(report / "report.md", incomplete);
  LogInfo("merged {} of {} folds into {}", finished.size(), planned.size(), report.string());
  return r;
}

}  // namespace handpose::experiment
