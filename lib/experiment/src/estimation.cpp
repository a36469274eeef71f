#include "handpose/experiment/estimation.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>

#include <fmt/format.h>

#include "handpose/core/atomic_file.hpp"
#include "handpose/core/error.hpp"
#include "handpose/core/logging.hpp"
#include "handpose/core/progress.hpp"
#include "handpose/estimation/session_file.hpp"
#include "handpose/eval/fold_output.hpp"
#include "handpose/experiment/estimation_report.hpp"
#include "handpose/experiment/merge.hpp"
#include "handpose/io/h5_file.hpp"
#include "handpose/kinematics/hand_model.hpp"
#include "estimation_internal.hpp"

namespace handpose::experiment {

namespace fs = std::filesystem;
using estimation::EvaluationResult;
using estimation::MethodResult;
using estimation::ModeResult;
using nlohmann::json;

namespace {

constexpr int kFoldFormatVersion = io::kEstimationFoldVersion;
constexpr const char* kModes[] = {estimation::kLabelsGiven, estimation::kLabelsEstimated, estimation::kLabelsStreaming};

// JSON keeps every finite double exactly (shortest round-trip form); the rest as text.
json JsonNumber(double v) { return std::isfinite(v) ? json(v) : json(fmt::format("{}", v)); }
double NumFrom(const json& j) { return j.is_string() ? std::stod(j.get<std::string>()) : j.get<double>(); }

json IntMap(const std::map<int, int>& m) {
  json j = json::object();
  for (const auto& [k, v] : m) j[std::to_string(k)] = v;
  return j;
}
std::map<int, int> IntMapFrom(const json& j) {
  std::map<int, int> m;
  for (const auto& [k, v] : j.items()) m[std::stoi(k)] = v.get<int>();
  return m;
}

std::string WrittenBy(const std::string& path) {
  try {
    const io::H5Reader reader(path, estimation::kSessionFormat, estimation::kSessionFormatVersion);
    if (reader.Has("/provenance")) return reader.ReadAttrString("/provenance", "tool");
  } catch (const Error&) {
  }
  return "";
}

estimation::EvaluationOptions EvaluationOptionsOf(const EstimationOptions& c) {
  estimation::EvaluationOptions options;
  options.methods = c.methods;
  options.lifted_value_in = c.lifted_value_in;
  options.ridge_lambda = c.ridge;
  options.pose_space.translation_scale_per_cm = c.translation_scale_per_cm;
  options.pose_space.method = c.nn_method == "brute_force" ? estimation::NnMethod::kBruteForce : estimation::NnMethod::kKdTree;
  options.pcb.iterations = c.pcb_iterations;
  options.min_combination_share = c.min_combination_share;
  options.seed = c.seed;
  options.timing_repeats = c.timing_repeats;
  options.trace_iterations = c.trace_iterations;
  options.trace_frames = c.trace_frames;
  return options;
}

// The data a run reads, once per process.
struct PreparedEstimation {
  kinematics::HandModel model;
  estimation::TrainingSet train, test;
  internal::EstimationPlan plan;
  RunRecord record;
};

PreparedEstimation Prepare(const EstimationOptions& c) {
  ValidateEstimationOptions(c);
  PreparedEstimation p{kinematics::HandModel::FromToml(c.hand_model), {}, {}, {}, {}};
  p.train = estimation::ReadSession(c.train, &p.model);
  Provenance provenance;
  provenance.tool = c.tool;
  provenance.command_line = c.command_line;
  provenance.config_toml = RunConfigToml(c.config_toml, "estimation");
  provenance.seed = c.seed;
  provenance.created_utc = UtcNowIso8601();
  provenance.AddInput(c.train);
  provenance.AddInput(c.hand_model);
  json experiment = {{"train", c.train}, {"loto", c.loto}, {"hand_model", c.hand_model}, {"methods", c.methods},
                     {"pcb_iterations", c.pcb_iterations}, {"lifted_value_in", c.lifted_value_in},
                     {"min_combination_share", c.min_combination_share}};
  if (const auto by = WrittenBy(c.train); !by.empty()) experiment["train_written_by"] = by;
  p.plan.loto = c.loto;
  if (c.loto) {
    std::vector<int> trials = p.train.trial;
    std::sort(trials.begin(), trials.end());
    trials.erase(std::unique(trials.begin(), trials.end()), trials.end());
    if (trials.size() < 2)
      throw InputError(fmt::format("{}: leave-one-trial-out: expected at least 2 trials in the session, got {}", c.train, trials.size()));
    for (std::size_t k = 0; k < trials.size(); ++k)
      p.plan.folds.push_back({static_cast<int>(k), fmt::format("trial-{}", trials[k]), trials[k]});
  } else {
    p.test = estimation::ReadSession(c.test, &p.model);
    provenance.AddInput(c.test);
    experiment["test"] = c.test;
    if (const auto by = WrittenBy(c.test); !by.empty()) experiment["test_written_by"] = by;
    p.plan.folds.push_back({0, "test", -1});
  }
  p.record.experiment = "estimation";
  p.record.config_toml = provenance.config_toml;
  p.record.provenance = provenance.ToJson();
  p.record.report = {{"train", c.train}, {"test", c.test}, {"loto", c.loto}, {"pcb_iterations", c.pcb_iterations},
                     {"lifted_value_in", c.lifted_value_in}, {"min_combination_share", c.min_combination_share},
                     {"trace_frames", c.trace_frames}, {"experiment", experiment}};
  return p;
}

json PlanToJson(const internal::EstimationPlan& plan) {
  json j = {{"format", internal::kEstimationFoldsFormat}, {"format_version", io::kEstimationFoldsVersion}, {"split", plan.loto ? "trial" : "pair"},
            {"folds", json::array()}};
  for (const auto& f : plan.folds) j["folds"].push_back({{"index", f.index}, {"name", f.name}, {"test_trial", f.test_trial}});
  return j;
}

void WritePlanFiles(const EstimationOptions& c, const PreparedEstimation& p, OtherRun other) {
  if (std::getenv("HANDPOSE_CROSSVAL_CHILD") == nullptr) WriteOrCheckRunRecord(c.report, p.record, other);
  const fs::path file = c.report / "folds.json";
  const std::string text = PlanToJson(p.plan).dump(2) + "\n";
  if (fs::exists(file)) {
    if (ReadFile(file) != text)
      throw ConfigError(fmt::format("{}: planned other folds than this run's (other sessions or --loto); use another --report", file.string()));
  } else {
    WriteFileAtomic(file, text);
  }
}

Plan MakePlan(const EstimationOptions& c, const internal::EstimationPlan& ep) {
  Plan plan;
  plan.experiment = "estimation";
  plan.report_dir = c.report;
  for (const auto& f : ep.folds) plan.folds.push_back({f.index, f.name, FoldDir(c.report, f.index, f.name)});
  if (!c.argv.empty()) {
    plan.fold_command = EditArgv(c.argv, PerProcessOptions(), PerProcessFlags(), {{"--fold", "env"}});
    plan.merge_command = {c.argv.front(), "merge", "--report", c.report.string()};
  }
  return plan;
}

void WriteFold(const fs::path& dir, const internal::EstimationFold& fold, const EvaluationResult& r,
               const estimation::PoseLayout& layout, json info) {
  fs::create_directories(dir);
  fs::remove(dir / eval::kFoldDoneMarker);
  {
    io::H5Writer w(dir / "result.h5", internal::kEstimationFoldFormat, kFoldFormatVersion);
    // Empty arrays are left out (a fold may evaluate no frame); the reader treats absent as empty.
    const auto vec = [&](const std::string& name, const auto& v) {
      if (!v.empty()) w.WriteVector(name, v);
    };
    vec("/frames", r.frames);
    vec("/num_contacts", r.num_contacts);
    vec("/down_mask", r.down_mask);
    vec("/trial", r.trial);
    vec("/time_s", r.time_s);
    if (r.truth.rows() > 0) w.WriteMatrix("/truth", r.truth);
    vec("/trace_iterations", r.trace_iterations);
    vec("/trace_wrist_cm", r.trace_wrist_cm);
    vec("/trace_joint_angle_deg", r.trace_joint_angle_deg);
    for (const auto& m : r.methods)
      for (const auto& [mode, mr] : m.modes) {
        const std::string g = "/methods/" + m.name + "/" + mode;
        vec(g + "/wrist_cm", mr.wrist_cm);
        vec(g + "/joint_angle_deg", mr.joint_angle_deg);
        vec(g + "/label_correct", mr.label_correct);
        if (mr.poses.rows() > 0) w.WriteMatrix(g + "/poses", mr.poses);
      }
    w.Commit();
  }
  info["name"] = fold.name;
  info["index"] = fold.index;
  info["test_trial"] = fold.test_trial;
  info["layout"] = {{"dof_names", layout.dof_names}, {"angular", layout.angular}, {"wraps", layout.wraps}};
  info["num_train_frames"] = r.num_train_frames;
  info["skipped_too_few_contacts"] = r.skipped_too_few_contacts;
  info["skipped_unseen_combination"] = r.skipped_unseen_combination;
  info["train_combination_frames"] = IntMap(r.train_combination_frames);
  info["skipped_combination_frames"] = IntMap(r.skipped_combination_frames);
  info["methods"] = json::array();
  for (const auto& m : r.methods) {
    json jm = {{"name", m.name}, {"time_per_pose_ms", JsonNumber(m.time_per_pose_ms)},
               {"time_per_frame_labelling_ms", JsonNumber(m.time_per_frame_labelling_ms)}, {"relabels_streaming", m.relabels_streaming},
               {"modes", json::array()}};
    for (const auto& [mode, mr] : m.modes) jm["modes"].push_back(mode);
    info["methods"].push_back(jm);
  }
  info["fit_summaries"] = json::object();
  for (const auto& [name, s] : r.fit_summaries) {
    json rmse = json::array();
    for (Eigen::Index i = 0; i < s.train_rmse.size(); ++i) rmse.push_back(JsonNumber(s.train_rmse[i]));
    info["fit_summaries"][name] = {{"num_samples", s.num_samples}, {"num_features", s.num_features}, {"numerical_rank", s.numerical_rank},
                                   {"condition_number", JsonNumber(s.condition_number)}, {"train_rmse", rmse}, {"fit_seconds", JsonNumber(s.fit_s)}};
  }
  info["holdout"] = json::object();
  for (const auto& [name, h] : r.holdout)
    info["holdout"][name] = {{"train_frames", h.train_frames}, {"holdout_frames", h.holdout_frames}, {"wrist_cm", JsonNumber(h.wrist_cm)},
                             {"joint_angle_deg", JsonNumber(h.joint_angle_deg)}};
  info["explained_variance"] = json::object();
  for (const auto& [k, v] : r.explained_variance) info["explained_variance"][std::to_string(k)] = JsonNumber(v);
  WriteFileAtomic(dir / "fold.json", info.dump(2) + "\n");
  WriteFileAtomic(dir / eval::kFoldDoneMarker, fold.name + "\n");
}

EvaluationResult ReadFold(const fs::path& dir, estimation::PoseLayout* layout) {
  if (!eval::FoldComplete(dir))
    throw InputError::At(dir.string(), eval::kFoldDoneMarker, "a finished fold folder (DONE marker)", fs::is_directory(dir) ? "no marker" : "no such folder");
  const std::string jfile = (dir / "fold.json").string();
  EvaluationResult r;
  json j;
  try {
    j = json::parse(ReadFile(dir / "fold.json"));
    const json& l = j.at("layout");
    *layout = estimation::PoseLayout::FromNames(l.at("dof_names").get<std::vector<std::string>>(), l.at("angular").get<std::vector<bool>>(),
                                                l.at("wraps").get<std::vector<bool>>(), jfile);
    r.num_train_frames = j.at("num_train_frames").get<int>();
    r.skipped_too_few_contacts = j.at("skipped_too_few_contacts").get<int>();
    r.skipped_unseen_combination = j.at("skipped_unseen_combination").get<int>();
    r.train_combination_frames = IntMapFrom(j.at("train_combination_frames"));
    r.skipped_combination_frames = IntMapFrom(j.at("skipped_combination_frames"));
    for (const auto& [name, s] : j.at("fit_summaries").items()) {
      estimation::EncoderFitSummary f;
      f.num_samples = s.at("num_samples").get<int>();
      f.num_features = s.at("num_features").get<int>();
      f.numerical_rank = s.at("numerical_rank").get<int>();
      f.condition_number = NumFrom(s.at("condition_number"));
      f.fit_s = NumFrom(s.at("fit_seconds"));
      f.train_rmse.resize(static_cast<Eigen::Index>(s.at("train_rmse").size()));
      for (std::size_t i = 0; i < s.at("train_rmse").size(); ++i) f.train_rmse[static_cast<Eigen::Index>(i)] = NumFrom(s.at("train_rmse")[i]);
      r.fit_summaries[name] = f;
    }
    for (const auto& [name, h] : j.at("holdout").items())
      r.holdout[name] = {h.at("train_frames").get<int>(), h.at("holdout_frames").get<int>(), NumFrom(h.at("wrist_cm")),
                         NumFrom(h.at("joint_angle_deg"))};
    for (const auto& [k, v] : j.at("explained_variance").items()) r.explained_variance[std::stoi(k)] = NumFrom(v);
  } catch (const json::exception& e) {
    throw InputError::At(jfile, "", "an estimation fold record", e.what());
  }
  const io::H5Reader h(dir / "result.h5", internal::kEstimationFoldFormat, kFoldFormatVersion);
  const auto ints = [&](const std::string& name) { return h.Has(name) ? h.ReadVector<int>(name) : std::vector<int>{}; };
  const auto doubles = [&](const std::string& name) { return h.Has(name) ? h.ReadVector<double>(name) : std::vector<double>{}; };
  const Eigen::Index dofs = layout->num_dofs();
  const auto matrix = [&](const std::string& name) {
    return h.Has(name) ? h.ReadMatrixD(name, dofs) : Eigen::MatrixXd(0, dofs);
  };
  r.frames = ints("/frames");
  r.num_contacts = ints("/num_contacts");
  r.down_mask = ints("/down_mask");
  r.trial = ints("/trial");
  r.time_s = doubles("/time_s");
  r.truth = matrix("/truth");
  r.trace_iterations = ints("/trace_iterations");
  r.trace_wrist_cm = doubles("/trace_wrist_cm");
  r.trace_joint_angle_deg = doubles("/trace_joint_angle_deg");
  const std::size_t n = r.frames.size();
  if (r.num_contacts.size() != n || r.down_mask.size() != n || r.trial.size() != n || r.time_s.size() != n ||
      static_cast<std::size_t>(r.truth.rows()) != n)
    throw InputError::At((dir / "result.h5").string(), "/frames", fmt::format("{} rows in every per-frame array", n), "other sizes");
  for (const auto& jm : j.at("methods")) {
    MethodResult m;
    m.name = jm.at("name").get<std::string>();
    m.time_per_pose_ms = NumFrom(jm.at("time_per_pose_ms"));
    m.time_per_frame_labelling_ms = NumFrom(jm.at("time_per_frame_labelling_ms"));
    m.relabels_streaming = jm.at("relabels_streaming").get<int>();
    for (const auto& jmode : jm.at("modes")) {
      const std::string mode = jmode.get<std::string>();
      const std::string g = "/methods/" + m.name + "/" + mode;
      ModeResult mr;
      mr.wrist_cm = doubles(g + "/wrist_cm");
      mr.joint_angle_deg = doubles(g + "/joint_angle_deg");
      mr.label_correct = ints(g + "/label_correct");
      mr.poses = matrix(g + "/poses");
      if (mr.wrist_cm.size() != n || mr.joint_angle_deg.size() != n || static_cast<std::size_t>(mr.poses.rows()) != n)
        throw InputError::At((dir / "result.h5").string(), g, fmt::format("{} rows", n), "other sizes");
      m.modes[mode] = std::move(mr);
    }
    r.methods.push_back(std::move(m));
  }
  return r;
}

void RunFoldOn(const EstimationOptions& c, const PreparedEstimation& p, int k) {
  const internal::EstimationFold& fold = p.plan.folds[static_cast<std::size_t>(k)];
  const fs::path dir = FoldDir(c.report, k, fold.name);
  if (eval::FoldComplete(dir)) {
    LogInfo("fold {} ({}): finished before, skipped ({})", k, fold.name, dir.string());
    return;
  }
  const LogTee log(dir / "log.txt");
  const auto t0 = std::chrono::steady_clock::now();
  estimation::EvaluationOptions options = EvaluationOptionsOf(c);
  EvaluationResult r;
  if (!p.plan.loto) {
    LogInfo("fold {} ({}): {} training frames, {} test frames", k, fold.name, p.train.size(), p.test.size());
    r = estimation::EvaluateMethods(p.model, p.train, p.test, options);
  } else {
    std::vector<int> train_rows, test_rows;
    for (int i = 0; i < p.train.size(); ++i) (p.train.trial[static_cast<std::size_t>(i)] == fold.test_trial ? test_rows : train_rows).push_back(i);
    LogInfo("leave-one-trial-out: fold {}/{} (trial {}, {} test frames)", k + 1, p.plan.folds.size(), fold.test_trial, test_rows.size());
    if (k > 0) {
      options.timing_repeats = 0;  // timings and the hold-out check come from the first fold
      options.holdout_fraction = 0;
    }
    r = estimation::EvaluateMethods(p.model, p.train.Subset(train_rows), p.train.Subset(test_rows), options);
    for (auto& f : r.frames) f = test_rows[static_cast<std::size_t>(f)];  // rows of the session
  }
  const json info = {{"seconds", std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count()}, {"threads", c.threads}};
  WriteFold(dir, fold, r, p.train.layout, info);
}

std::vector<int> MissingOf(const EstimationOptions& c, const internal::EstimationPlan& plan) {
  std::vector<int> missing;
  for (const auto& f : plan.folds)
    if (!eval::FoldComplete(FoldDir(c.report, f.index, f.name))) missing.push_back(f.index);
  return missing;
}

}  // namespace

namespace internal {

EstimationPlan ReadEstimationPlan(const fs::path& file) {
  json j;
  try {
    j = json::parse(ReadFile(file));
  } catch (const json::parse_error& e) {
    throw InputError::At(file.string(), "", "JSON", e.what());
  }
  if (j.value("format", "") != kEstimationFoldsFormat)
    throw InputError::At(file.string(), "format", std::string("\"") + kEstimationFoldsFormat + "\"", j.contains("format") ? j["format"].dump() : "none");
  EstimationPlan plan;
  try {
    plan.loto = j.at("split").get<std::string>() == "trial";
    for (const auto& f : j.at("folds"))
      plan.folds.push_back({f.at("index").get<int>(), f.at("name").get<std::string>(), f.at("test_trial").get<int>()});
  } catch (const json::exception& e) {
    throw InputError::At(file.string(), "folds", "split, folds[{index, name, test_trial}]", e.what());
  }
  return plan;
}

EvaluationResult JoinFolds(const std::vector<EvaluationResult>& folds, bool loto, int trace_frames) {
  if (folds.empty()) throw InputError("estimation merge: no fold");
  if (!loto) return folds.front();
  // As estimation::EvaluateLeaveOneTrialOut: per-frame results concatenated in fold order,
  // timings, fits and the hold-out check from the first fold, the PCB trace weighted by frames.
  EvaluationResult all;
  const EvaluationResult& first = folds.front();
  const Eigen::Index dofs = first.truth.cols();
  all.num_folds = static_cast<int>(folds.size());
  all.truth.resize(0, dofs);
  all.fit_summaries = first.fit_summaries;
  all.holdout = first.holdout;
  all.explained_variance = first.explained_variance;
  all.trace_iterations = first.trace_iterations;
  all.trace_wrist_cm.assign(first.trace_wrist_cm.size(), 0.0);
  all.trace_joint_angle_deg.assign(first.trace_joint_angle_deg.size(), 0.0);
  all.methods = first.methods;
  for (auto& m : all.methods)
    for (auto& [mode, mr] : m.modes) {
      mr = ModeResult();
      mr.poses.resize(0, dofs);
    }
  all.num_train_frames = first.num_train_frames;
  all.train_combination_frames = first.train_combination_frames;
  double total_w = 0;
  for (std::size_t fold = 0; fold < folds.size(); ++fold) {
    const EvaluationResult& r = folds[fold];
    if (r.methods.size() != all.methods.size()) throw InputError(fmt::format("estimation merge: fold {} has other methods", fold));
    const double w = static_cast<double>(std::min<std::size_t>(r.frames.size(), static_cast<std::size_t>(trace_frames)));
    for (std::size_t i = 0; i < r.trace_wrist_cm.size() && i < all.trace_wrist_cm.size(); ++i) {
      all.trace_wrist_cm[i] += w * r.trace_wrist_cm[i];
      all.trace_joint_angle_deg[i] += w * r.trace_joint_angle_deg[i];
    }
    total_w += w;
    all.frames.insert(all.frames.end(), r.frames.begin(), r.frames.end());
    all.num_contacts.insert(all.num_contacts.end(), r.num_contacts.begin(), r.num_contacts.end());
    all.down_mask.insert(all.down_mask.end(), r.down_mask.begin(), r.down_mask.end());
    all.trial.insert(all.trial.end(), r.trial.begin(), r.trial.end());
    all.time_s.insert(all.time_s.end(), r.time_s.begin(), r.time_s.end());
    const Eigen::Index old_rows = all.truth.rows();
    all.truth.conservativeResize(old_rows + r.truth.rows(), Eigen::NoChange);
    all.truth.bottomRows(r.truth.rows()) = r.truth;
    all.skipped_too_few_contacts += r.skipped_too_few_contacts;
    all.skipped_unseen_combination += r.skipped_unseen_combination;
    for (const auto& [mask, count] : r.skipped_combination_frames) all.skipped_combination_frames[mask] += count;
    for (std::size_t m = 0; m < r.methods.size(); ++m) {
      MethodResult& dst = all.methods[m];
      dst.relabels_streaming += r.methods[m].relabels_streaming;
      if (fold == 0) {
        dst.time_per_pose_ms = r.methods[m].time_per_pose_ms;
        dst.time_per_frame_labelling_ms = r.methods[m].time_per_frame_labelling_ms;
      }
      for (const auto& [mode, src] : r.methods[m].modes) {
        ModeResult& d = dst.modes[mode];
        d.wrist_cm.insert(d.wrist_cm.end(), src.wrist_cm.begin(), src.wrist_cm.end());
        d.joint_angle_deg.insert(d.joint_angle_deg.end(), src.joint_angle_deg.begin(), src.joint_angle_deg.end());
        d.label_correct.insert(d.label_correct.end(), src.label_correct.begin(), src.label_correct.end());
        const Eigen::Index rows = d.poses.rows();
        d.poses.conservativeResize(rows + src.poses.rows(), Eigen::NoChange);
        d.poses.bottomRows(src.poses.rows()) = src.poses;
      }
    }
  }
  if (total_w > 0)
    for (std::size_t i = 0; i < all.trace_wrist_cm.size(); ++i) {
      all.trace_wrist_cm[i] /= total_w;
      all.trace_joint_angle_deg[i] /= total_w;
    }
  return all;
}

json MergeEstimation(const RunRecord& record, const EstimationPlan& plan, const std::vector<fs::path>& fold_dirs,
                     const std::vector<std::string>& missing, const fs::path& report) {
  std::vector<EvaluationResult> folds;
  estimation::PoseLayout layout;
  std::vector<json> fold_info;
  for (const auto& dir : fold_dirs) {
    folds.push_back(ReadFold(dir, &layout));
    const json j = json::parse(ReadFile(dir / "fold.json"));
    fold_info.push_back({{"name", j.value("name", "")}, {"index", j.value("index", 0)}, {"seconds", j.value("seconds", 0.0)},
                         {"threads", j.value("threads", 1)}});
  }
  const json& ro = record.report;
  const EvaluationResult r = JoinFolds(folds, plan.loto, ro.value("trace_frames", 300));
  EstimationReportInfo info;
  info.train = ro.value("train", "");
  info.test = ro.value("test", "");
  info.loto = plan.loto;
  info.pcb_iterations = ro.value("pcb_iterations", 100);
  info.lifted_value_in = ro.value("lifted_value_in", -1.0);
  info.min_combination_share = ro.value("min_combination_share", 0.01);
  info.config_toml = record.config_toml;
  info.provenance = record.provenance;
  info.experiment = ro.value("experiment", json::object());
  info.experiment["evaluated_frames"] = r.frames.size();
  info.experiment["skipped_too_few_contacts"] = r.skipped_too_few_contacts;
  info.experiment["skipped_unseen_combination"] = r.skipped_unseen_combination;
  info.experiment["folds"] = r.num_folds;
  info.experiment["fold_runs"] = fold_info;
  if (!missing.empty()) info.experiment["incomplete"] = {{"merged_folds", folds.size()}, {"planned_folds", plan.folds.size()}, {"missing", missing}};
  return WriteEstimationReport(r, layout, info, report).results;
}

}  // namespace internal

void ValidateEstimationOptions(const EstimationOptions& c) {
  if (c.loto == !c.test.empty()) throw UsageError("give exactly one of --test TEST.h5 and --loto");
  for (const auto& [what, path] : {std::pair{"--train", c.train}, std::pair{"--test", c.test}, std::pair{"--hand-model", c.hand_model}})
    if (!path.empty() && !fs::is_regular_file(path))
      throw ConfigError(fmt::format("{} {}: no such file{}", what, path,
                                    std::string(what) == "--hand-model" ? " (run from the repository root or pass --hand-model)" : ""));
  if (c.report.empty()) throw UsageError("--report: an output folder is needed");
  if (c.jobs < 1) throw UsageError("--jobs: expected >= 1");
  if (const std::string why = EvaluationOptionsOf(c).Validate(); !why.empty()) throw UsageError(why);
}

Plan PlanEstimation(const EstimationOptions& c) {
  const PreparedEstimation p = Prepare(c);
  WritePlanFiles(c, p, OtherRun::kRefuse);
  return MakePlan(c, p.plan);
}

PlannedFold RunEstimationFold(const EstimationOptions& c, const std::string& fold) {
  const PreparedEstimation p = Prepare(c);
  const int k = SelectFold(fold, p.plan.folds.size());
  WritePlanFiles(c, p, OtherRun::kRefuse);
  RunFoldOn(c, p, k);
  return MakePlan(c, p.plan).folds[static_cast<std::size_t>(k)];
}

json RunEstimation(const EstimationOptions& c) {
  const PreparedEstimation p = Prepare(c);
  WritePlanFiles(c, p, OtherRun::kReplace);
  const std::vector<int> missing = MissingOf(c, p.plan);
  if (missing.size() < p.plan.folds.size())
    LogInfo("{} of {} folds finished before; running the other {}", p.plan.folds.size() - missing.size(), p.plan.folds.size(), missing.size());
  if (c.jobs > 1 && missing.size() > 1) {
    if (c.argv.empty()) throw UsageError("--jobs > 1 needs the command line to start fold processes (EstimationOptions::argv)");
    const int jobs = std::min<int>(c.jobs, static_cast<int>(missing.size()));
    const int threads_each = std::max(1, c.threads / jobs);
    RunFoldProcesses(missing, jobs, [&](int k) {
      return EditArgv(c.argv, PerProcessOptions(), PerProcessFlags(),
                      {{"--fold", std::to_string(k)}, {"--threads", std::to_string(threads_each)}, {"--quiet", ""}});
    });
  } else {
    for (const int k : missing) {
      ThrowIfInterrupted();
      RunFoldOn(c, p, k);
    }
  }
  MergeOptions m;
  m.run_dir = c.report;
  return Merge(m);
}

}  // namespace handpose::experiment
