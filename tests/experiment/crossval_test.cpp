// The experiment layer in-process: per-fold runs plus Merge give the all-in-one run's
// results.json, report.md, config.toml and provenance number for number (grasp with the
// centroid baseline, estimation leave-one-trial-out against estimation's own
// EvaluateLeaveOneTrialOut); merge refuses missing folds unless told; each fold has its log;
// the run record refuses a second run with other options; a resumed network's seconds
// include the interrupted part (libtorch builds).
#include <algorithm>
#include <cstdlib>
#include <filesystem>

#include <fmt/format.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "../estimation/synthetic_session.hpp"
#include "../eval/synthetic_grasps.hpp"
#include "handpose/core/error.hpp"
#include "handpose/estimation/evaluation.hpp"
#include "handpose/estimation/session_file.hpp"
#include "handpose/experiment/estimation.hpp"
#include "handpose/experiment/grasp.hpp"
#include "handpose/experiment/merge.hpp"
#include "handpose/experiment/plan.hpp"
#include "handpose/experiment/predictors.hpp"
#include "handpose/io/grasp_samples.hpp"
#include "testing/testing.hpp"

namespace handpose::experiment {
namespace {
namespace HANDPOSE_TEST_FILE_ID {

namespace fs = std::filesystem;
using nlohmann::json;

json ReadJson(const fs::path& p) { return json::parse(testing::ReadText(p)); }

// What legitimately differs between two runs of the same experiment: when and by which
// command line it ran, wall-clock seconds, and the thread count (checked on its own).
json Strip(json j) {
  if (j.is_object()) {
    for (const char* k : {"created_utc", "command_line", "seconds", "cpu_seconds", "train_seconds", "fold_runs", "threads"}) j.erase(k);
    for (auto& [key, value] : j.items()) value = Strip(value);
  } else if (j.is_array()) {
    for (auto& v : j) v = Strip(v);
  }
  return j;
}

// The per-process keys (fold, jobs, threads) are in the merged configuration of a real run.
std::string Config(const std::string& extra) {
  return "seed = 7\nthreads = 1\njson = false\n[grasp]\nsplit = \"subject\"\nnetworks = [\"centroid\"]\n" + extra;
}

class GraspExperiment : public ::testing::Test {
 protected:
  void SetUp() override {
    io::WriteGraspSamples(dir_ / "samples.h5", testing::SyntheticGrasps({.subjects = 3, .objects = 2, .classes = 3}));
    o_.data = {(dir_ / "samples.h5").string()};
    o_.split = "subject";
    o_.networks = {"centroid"};
    o_.figures = false;
    o_.frame_stride = 2;  // gives the report an "extra" entry that the merge must keep
    o_.thesis_table = "6.3";
    o_.seed = 7;
    o_.show_progress = false;
    o_.config_toml = Config("jobs = 1\nfold = \"\"\n");
    o_.command_line = "handpose-crossval grasp (all folds)";
  }
  GraspOptions Folded(const std::string& report, const std::string& fold) const {
    GraspOptions o = o_;
    o.report = dir_ / report;
    o.config_toml = Config("jobs = 1\nfold = \"" + fold + "\"\n");
    o.command_line = "handpose-crossval grasp --fold " + fold;
    o.threads = 2;  // recorded per fold, and not part of the run's configuration
    return o;
  }
  testing::TempDir dir_;
  GraspOptions o_;
};

TEST_F(GraspExperiment, FoldsPlusMergeEqualTheAllInOneRun) {
  GraspOptions all = o_;
  all.report = dir_ / "all";
  const json r_all = RunGrasp(all);
  ASSERT_EQ(r_all["folds"].size(), 3u);

  const Plan plan = PlanGrasp(Folded("array", "env"));
  ASSERT_EQ(plan.folds.size(), 3u);
  EXPECT_EQ(plan.folds[0].name, "s1");
  EXPECT_TRUE(fs::exists(dir_ / "array" / "folds.json"));
  EXPECT_TRUE(fs::exists(dir_ / "array" / "run.json"));
  for (const auto& f : plan.folds) {
    const PlannedFold done = RunGraspFold(Folded("array", std::to_string(f.index)), std::to_string(f.index));
    EXPECT_EQ(done.dir, f.dir);
    EXPECT_TRUE(fs::exists(f.dir / "DONE"));
    // Each fold keeps its own log.
    EXPECT_NE(testing::ReadText(f.dir / "log.txt").find(fmt::format("fold {} ({})", f.index, f.name)), std::string::npos);
  }
  MergeOptions m;
  m.run_dir = dir_ / "array";
  const json r_merged = Merge(m);

  const json a = ReadJson(dir_ / "all" / "results.json"), b = ReadJson(dir_ / "array" / "results.json");
  EXPECT_EQ(Strip(a), Strip(b));
  EXPECT_EQ(a["results"], b["results"]);  // bit for bit: no tolerance
  EXPECT_EQ(a["extra"]["frame_stride"]["stride"], 2);
  EXPECT_EQ(b["extra"], a["extra"]);
  // The run's provenance, not the merge's: seed, inputs with their sha256, tool version.
  EXPECT_EQ(b["provenance"]["seed"], 7);
  ASSERT_EQ(b["provenance"]["inputs"].size(), 1u);
  EXPECT_EQ(b["provenance"]["inputs"], a["provenance"]["inputs"]);
  EXPECT_EQ(b["provenance"]["inputs"][0]["sha256"].get<std::string>().size(), 64u);
  EXPECT_EQ(b["provenance"]["tool_version"], a["provenance"]["tool_version"]);
  EXPECT_EQ(testing::ReadText(dir_ / "all" / "config.toml"), testing::ReadText(dir_ / "array" / "config.toml"));
  EXPECT_EQ(testing::ReadText(dir_ / "all" / "config.toml").find("fold"), std::string::npos);
  EXPECT_EQ(Strip(ReadJson(dir_ / "all" / "provenance.json")), Strip(ReadJson(dir_ / "array" / "provenance.json")));
  const std::string md_all = testing::ReadText(dir_ / "all" / "report.md");
  EXPECT_EQ(md_all, testing::ReadText(dir_ / "array" / "report.md"));
  EXPECT_NE(md_all.find("## Additional results"), std::string::npos);
  // Each fold's thread count is recorded (the libtorch networks' last digits depend on it).
  for (std::size_t k = 0; k < 3; ++k) {
    EXPECT_EQ(a["folds"][k]["info"]["threads"], 1);
    EXPECT_EQ(b["folds"][k]["info"]["threads"], 2);
  }
  EXPECT_EQ(r_merged["results"], a["results"]);
}

TEST_F(GraspExperiment, MergeNamesEveryMissingFoldUnlessAllowed) {
  const Plan plan = PlanGrasp(Folded("part", "env"));
  RunGraspFold(Folded("part", "1"), "1");
  MergeOptions m;
  m.run_dir = dir_ / "part";
  try {
    Merge(m);
    FAIL() << "merge of 1 of 3 folds succeeded";
  } catch (const InputError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("2 of 3"), std::string::npos) << what;
    EXPECT_NE(what.find("s1 ("), std::string::npos) << what;
    EXPECT_NE(what.find("s3 ("), std::string::npos) << what;
    EXPECT_EQ(what.find("s2 ("), std::string::npos) << what;
  }
  EXPECT_FALSE(fs::exists(dir_ / "part" / "results.json"));
  // An unfinished fold (no DONE) counts as missing.
  RunGraspFold(Folded("part", "0"), "0");
  fs::remove(plan.folds[0].dir / "DONE");
  EXPECT_THROW(Merge(m), InputError);
  m.allow_incomplete = true;
  const json r = Merge(m);
  EXPECT_EQ(r["folds"].size(), 1u);
  const std::string md = testing::ReadText(dir_ / "part" / "report.md");
  EXPECT_EQ(md.rfind("**Incomplete report (--allow-incomplete): 1 of 3 planned folds merged; missing: s1", 0), 0u) << md.substr(0, 200);
  EXPECT_EQ(r["extra"]["incomplete"]["missing"].size(), 2u);
}

TEST_F(GraspExperiment, ARunRecordRefusesOtherOptions) {
  PlanGrasp(Folded("rec", "env"));
  GraspOptions other = Folded("rec", "0");
  other.steps = 20;  // another report
  other.config_toml = Config("steps = 20\n");
  EXPECT_THROW(RunGraspFold(other, "0"), ConfigError);
  GraspOptions same = Folded("rec", "2");
  EXPECT_NO_THROW(RunGraspFold(same, "2"));
  // A run of every fold replaces the other run (as run-all at another SCALE): its folds go.
  EXPECT_TRUE(fs::exists(FoldDir(dir_ / "rec", 2, "s3") / "DONE"));
  other.steps = 20;
  const json r = RunGrasp(other);
  EXPECT_EQ(r["results"]["centroid"]["accuracy_normalised_time"]["x"].size(), 20u);
  EXPECT_EQ(ReadRunRecord(dir_ / "rec").report["steps"], 20);
}

TEST_F(GraspExperiment, PlanCommandsAndFoldSelection) {
  GraspOptions o = Folded("cmd", "env");
  o.argv = {"/bin/handpose-crossval", "grasp", "--data", o_.data[0], "--split", "subject", "--networks", "centroid",
            "--report", (dir_ / "cmd").string(), "--jobs", "4", "--json", "--threads=3", "--submit", "slurm"};
  const Plan plan = PlanGrasp(o);
  const std::vector<std::string> want = {"/bin/handpose-crossval", "grasp", "--data", o_.data[0], "--split", "subject",
                                         "--networks", "centroid", "--report", (dir_ / "cmd").string(), "--fold", "env"};
  EXPECT_EQ(plan.fold_command, want);
  EXPECT_EQ(plan.merge_command, (std::vector<std::string>{"/bin/handpose-crossval", "merge", "--report", (dir_ / "cmd").string()}));
  EXPECT_EQ(PlannedFoldNames(dir_ / "cmd"), (std::vector<std::string>{"s1", "s2", "s3"}));
  ::setenv("SLURM_ARRAY_TASK_ID", "2", 1);
  EXPECT_EQ(SelectFold("env", 3), 2);
  ::setenv("SLURM_ARRAY_TASK_ID", "3", 1);
  EXPECT_THROW(SelectFold("env", 3), UsageError);
  ::unsetenv("SLURM_ARRAY_TASK_ID");
  EXPECT_EQ(SelectFold("", 3), -1);
  EXPECT_EQ(SelectFold("1", 3), 1);
  EXPECT_THROW(SelectFold("x", 3), UsageError);
}

TEST_F(GraspExperiment, ConfiguredPathsMustExist) {
  GraspOptions o = Folded("paths", "0");
  o.train_configs = (dir_ / "no-such-folder").string();
  EXPECT_NO_THROW(PlanGrasp(o));  // the centroid baseline trains no network: no configs needed
  o.networks = {"centroid", "gaze"};
  EXPECT_THROW(PlanGrasp(o), Error);  // ConfigError, or UsageError in a build without libtorch
  o = Folded("paths", "0");
  o.groups_file = (dir_ / "no-such.json").string();
  EXPECT_THROW(PlanGrasp(o), ConfigError);
  EXPECT_THROW(FindPredictor("nope"), UsageError);
  EXPECT_EQ(FindPredictor("centroid").name, "centroid");
}

// A fold interrupted in training resumes from its saved state, and its seconds count both
// parts; the likelihoods equal those of an uninterrupted fold.
TEST_F(GraspExperiment, ResumedFoldCountsEveryAttemptsSeconds) {
  try {
    FindPredictor("gaze");
  } catch (const UsageError&) {
    GTEST_SKIP() << "built without libtorch";
  }
  GraspOptions o = Folded("resume", "0");
  o.networks = {"gaze"};
  o.train_configs = (testing::SourceDir() / "configs" / "train").string();
  o.epochs = 2;
  o.threads = 1;
  o.config_toml = Config("epochs = 2\n");
  GraspOptions ref = o;
  ref.report = dir_ / "ref";
  RunGraspFold(ref, "0");
  o.interrupt_after_batches = 3;
  EXPECT_THROW(RunGraspFold(o, "0"), Interrupted);
  const fs::path dir = FoldDir(o.report, 0, "s1");
  ASSERT_TRUE(fs::exists(dir / "elapsed.json"));
  const double first_s = ReadJson(dir / "elapsed.json")["gaze"].get<double>();
  EXPECT_GT(first_s, 0);
  o.interrupt_after_batches = -1;
  RunGraspFold(o, "0");
  const json info = ReadJson(dir / "fold.json")["info"]["networks"]["gaze"];
  EXPECT_TRUE(info["resumed"].get<bool>());
  EXPECT_EQ(info["seconds_before_resume"].get<double>(), first_s);
  EXPECT_GT(info["seconds"].get<double>(), first_s);
  EXPECT_FALSE(fs::exists(dir / "elapsed.json"));
  MergeOptions ma, mb;
  ma.run_dir = o.report;
  ma.allow_incomplete = mb.allow_incomplete = true;
  mb.run_dir = ref.report;
  EXPECT_EQ(Merge(ma)["results"], Merge(mb)["results"]);
}

class EstimationExperiment : public ::testing::Test {
 protected:
  void SetUp() override {
    estimation::test::SyntheticOptions s;
    s.trials = 20;  // every finger combination twice, so leaving one trial out keeps it in training
    s.frames_per_trial = 12;
    session_ = estimation::test::MakeSyntheticSession(model_, s);
    estimation::WriteSession(dir_ / "train.h5", session_, Provenance{});
    o_.train = (dir_ / "train.h5").string();
    o_.loto = true;
    o_.hand_model = (testing::SourceDir() / "configs/hand/default-48dof.toml").string();
    o_.methods = {"quadratic", "nn", "pcb_ik"};
    o_.pcb_iterations = 10;
    o_.timing_repeats = 0;  // timings are wall-clock; everything else must be equal
    o_.trace_iterations = 5;
    o_.seed = 3;
    o_.config_toml = "seed = 3\n[estimation]\nloto = true\n";
  }
  testing::TempDir dir_;
  kinematics::HandModel model_ = estimation::test::LoadHand(testing::SourceDir());
  estimation::TrainingSet session_;
  EstimationOptions o_;
};

TEST_F(EstimationExperiment, LeaveOneTrialOutFoldsPlusMergeEqualTheAllInOneRun) {
  EstimationOptions all = o_;
  all.report = dir_ / "all";
  const json a = RunEstimation(all);
  EXPECT_EQ(a["experiment"]["folds"], 20);
  EXPECT_EQ(a["experiment"]["evaluated_frames"], 20 * 12);

  EstimationOptions per = o_;
  per.report = dir_ / "array";
  per.config_toml = o_.config_toml + "fold = \"env\"\njobs = 1\n";
  const Plan plan = PlanEstimation(per);
  ASSERT_EQ(plan.folds.size(), 20u);
  EXPECT_EQ(plan.folds[0].name, "trial-" + std::to_string(*std::min_element(session_.trial.begin(), session_.trial.end())));
  for (const auto& f : plan.folds) RunEstimationFold(per, std::to_string(f.index));
  MergeOptions m;
  m.run_dir = per.report;
  const json b = Merge(m);
  EXPECT_EQ(Strip(a), Strip(b));
  EXPECT_EQ(Strip(ReadJson(dir_ / "all" / "results.json")), Strip(ReadJson(dir_ / "array" / "results.json")));
  EXPECT_EQ(testing::ReadText(dir_ / "all" / "config.toml"), testing::ReadText(dir_ / "array" / "config.toml"));
  EXPECT_EQ(testing::ReadText(dir_ / "all" / "report.md"), testing::ReadText(dir_ / "array" / "report.md"));

  // Independently: estimation's own leave-one-trial-out in one call gives the same numbers.
  estimation::EvaluationOptions eo;
  eo.methods = o_.methods;
  eo.pcb.iterations = o_.pcb_iterations;
  eo.timing_repeats = 0;
  eo.trace_iterations = o_.trace_iterations;
  eo.seed = o_.seed;
  const estimation::EvaluationResult ref = estimation::EvaluateLeaveOneTrialOut(model_, session_, eo);
  for (const auto& method : ref.methods)
    for (const auto& [mode, mr] : method.modes) {
      const json& j = b[method.name][mode];
      double wrist = 0, angle = 0;
      for (double v : mr.wrist_cm) wrist += v;
      for (double v : mr.joint_angle_deg) angle += v;
      const double n = static_cast<double>(mr.wrist_cm.size());
      EXPECT_EQ(j["wrist_distance_cm"]["count"].get<double>(), n) << method.name << " " << mode;
      EXPECT_NEAR(j["wrist_distance_cm"]["mean"].get<double>(), wrist / n, 1e-12 * (1 + wrist / n)) << method.name << " " << mode;
      EXPECT_NEAR(j["joint_angle_deg"]["mean"].get<double>(), angle / n, 1e-12 * (1 + angle / n)) << method.name << " " << mode;
      if (!mr.label_correct.empty()) {
        double ok = 0;
        for (int c : mr.label_correct) ok += c;
        EXPECT_NEAR(j["labelling_accuracy"]["all_fingers"].get<double>(), ok / n, 1e-15) << method.name << " " << mode;
      }
    }
  EXPECT_EQ(b["experiment"]["skipped_too_few_contacts"], ref.skipped_too_few_contacts);
}

TEST_F(EstimationExperiment, PairIsOneFoldAndMissingInputsAreErrors) {
  EstimationOptions o = o_;
  o.loto = false;
  o.methods = {"quadratic"};
  estimation::test::SyntheticOptions s;
  s.trials = 4;
  s.frames_per_trial = 10;
  s.seed = 7;
  estimation::WriteSession(dir_ / "test.h5", estimation::test::MakeSyntheticSession(model_, s), Provenance{});
  o.test = (dir_ / "test.h5").string();
  o.report = dir_ / "pair";
  const Plan plan = PlanEstimation(o);
  ASSERT_EQ(plan.folds.size(), 1u);
  EXPECT_EQ(plan.folds[0].name, "test");
  const json r = RunEstimation(o);
  EXPECT_EQ(r["experiment"]["folds"], 1);
  EXPECT_EQ(r["provenance"]["inputs"].size(), 3u);  // train, hand model, test
  o.hand_model = (dir_ / "missing.toml").string();
  EXPECT_THROW(PlanEstimation(o), ConfigError);
}

}  // namespace HANDPOSE_TEST_FILE_ID
}  // namespace
}  // namespace handpose::experiment
