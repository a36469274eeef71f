// The real handpose-crossval binary: grasp / merge with the non-neural centroid network (no
// libtorch needed): usage errors, a full run, one-fold runs with DONE markers that a rerun
// skips, merge equal to the single run, parallel fold processes, and the task-grouping mode.
// plan / merge against folds.json, --help, and config paths relative to the config file.
// Only the single run renders figures (each PNG checked); the others pass --no-figures, since
// gnuplot dominates the run time of these small cases.
#include <cstdlib>
#include <filesystem>
#include <regex>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "handpose/io/grasp_samples.hpp"
#include "handpose/report/figure.hpp"
#include "synthetic_grasps.hpp"
#include "testing/testing.hpp"

namespace handpose::eval {
namespace {
namespace HANDPOSE_TEST_FILE_ID {

namespace fs = std::filesystem;
using nlohmann::json;
using testing::RunApp;

class CrossvalCli : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!fs::exists(testing::BinDir() / "handpose-crossval")) GTEST_SKIP() << "handpose-crossval not built";
    io::WriteGraspSamples(dir_ / "samples.h5", testing::SyntheticGrasps({.subjects = 3, .objects = 2, .classes = 3}));
  }
  std::string P(const std::string& leaf) const { return (dir_ / leaf).string(); }
  static json Results(const fs::path& dir) { return json::parse(testing::ReadText(dir / "results.json")); }
  testing::TempDir dir_;
};

std::vector<std::string> Args(std::vector<std::string> head, const std::vector<std::string>& tail) {
  head.insert(head.end(), tail.begin(), tail.end());
  return head;
}

TEST_F(CrossvalCli, UsageErrors) {
  auto r = RunApp("handpose-crossval", {"grasp", "--data", P("samples.h5"), "--split", "objects", "--networks", "centroid", "--report", P("r")});
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_NE(r.err.find("unknown split 'objects'"), std::string::npos) << r.err;
  r = RunApp("handpose-crossval", {"grasp", "--data", P("missing"), "--split", "subject", "--networks", "centroid", "--report", P("r")});
  EXPECT_EQ(r.exit_code, 2) << r.err;  // a path option that names nothing is a usage error (docs/cli.md)
  EXPECT_NE(r.err.find("missing"), std::string::npos) << r.err;
  r = RunApp("handpose-crossval", {"grasp", "--data", P("samples.h5"), "--split", "subject", "--networks", "centroid,nope", "--report", P("r")});
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_NE(r.err.find("unknown network 'nope'"), std::string::npos) << r.err;
  r = RunApp("handpose-crossval", {"grasp", "--data", P("samples.h5"), "--split", "subject", "--networks", "centroid", "--fold", "7", "--report", P("r")});
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_NE(r.err.find("0..2"), std::string::npos) << r.err;
  testing::WriteText(dir_ / "garbage.h5", "not hdf5");
  r = RunApp("handpose-crossval", {"grasp", "--data", P("garbage.h5"), "--split", "subject", "--networks", "centroid", "--report", P("r")});
  EXPECT_EQ(r.exit_code, 1) << r.err;
  EXPECT_NE(r.err.find("garbage.h5"), std::string::npos) << r.err;
  r = RunApp("handpose-crossval", {"merge", P("samples.h5"), "--report", P("m")});
  EXPECT_EQ(r.exit_code, 1) << r.err;
  EXPECT_NE(r.err.find("DONE"), std::string::npos) << r.err;
  // The subcommand's help lists the tool's options it accepts too.
  r = RunApp("handpose-crossval", {"grasp", "--help"});
  EXPECT_EQ(r.exit_code, 0) << r.err;
  for (const char* o : {"--threads", "--seed", "--jobs", "--fold", "--config"}) EXPECT_NE(r.out.find(o), std::string::npos) << o;
}

TEST_F(CrossvalCli, FoldsSkipResumeMergeAndJobs) {
  const std::vector<std::string> common = {"grasp", "--data", P("samples.h5"), "--split", "subject", "--networks", "centroid", "--thesis-table", "6.3"};
  // The single run.
  auto r = RunApp("handpose-crossval", Args(common, {"--report", P("single"), "--json"}));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const json summary = json::parse(r.out);
  EXPECT_EQ(summary["folds"], 3);
  const json single = Results(dir_ / "single");
  EXPECT_TRUE(fs::exists(dir_ / "single" / "report.md"));
  EXPECT_TRUE(fs::exists(dir_ / "single" / "folds.json"));
  // The centroid baseline sees the class-dependent gaze spot: far below chance.
  EXPECT_LT(single["results"]["centroid"]["mean_error"].get<double>(), 0.5 * single["chance_error"].get<double>());
  // Every figure renders at its requested size (heatmaps 800 x 700, line plots 960 x 600 px)
  // and is linked from report.md.
  const std::string md = testing::ReadText(dir_ / "single" / "report.md");
  ASSERT_GE(single["figures"].size(), 4u);  // confusion, area, accuracy over time, before touch
  for (const auto& f : single["figures"]) {
    const std::string stem = f.get<std::string>();
    const fs::path png = dir_ / "single" / (stem + ".png");
    const report::PngInfo info = report::ReadPngInfo(png);
    ASSERT_TRUE(info.valid) << png;
    const bool heatmap = stem.rfind("confusion-", 0) == 0;
    EXPECT_EQ(info.width, heatmap ? 800 : 960) << png;
    EXPECT_EQ(info.height, heatmap ? 700 : 600) << png;
    EXPECT_GT(fs::file_size(png), 5000u) << png;  // a blank 960 x 600 PNG is ~3 kB
    EXPECT_GT(fs::file_size(dir_ / "single" / (stem + ".svg")), 2000u) << png;
    EXPECT_NE(md.find("(" + stem + ".png)"), std::string::npos) << stem;
  }

  // One fold per call, as a SLURM array would; the second call of fold 0 skips it.
  for (const char* k : {"0", "1", "2"}) {
    r = RunApp("handpose-crossval", Args(common, {"--report", P("array"), "--fold", k, "--no-figures"}));
    ASSERT_EQ(r.exit_code, 0) << r.err;
  }
  const fs::path fold0 = dir_ / "array" / "folds" / "fold-00-s1";
  ASSERT_TRUE(fs::exists(fold0 / "DONE"));
  EXPECT_FALSE(fs::exists(dir_ / "array" / "results.json"));  // one-fold runs write no report
  const auto stamp = fs::last_write_time(fold0 / "predictions.h5");
  r = RunApp("handpose-crossval", Args(common, {"--report", P("array"), "--fold", "0", "--no-figures"}));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.err.find("skipped"), std::string::npos) << r.err;
  EXPECT_EQ(fs::last_write_time(fold0 / "predictions.h5"), stamp);
  // A fold without its marker (an interrupted run) is redone by the next full run.
  fs::remove(dir_ / "array" / "folds" / "fold-01-s2" / "DONE");
  r = RunApp("handpose-crossval", Args(common, {"--report", P("array"), "--no-figures"}));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.err.find("2 of 3 folds finished before"), std::string::npos) << r.err;
  EXPECT_EQ(fs::last_write_time(fold0 / "predictions.h5"), stamp);

  // merge of the fold folders = the single run.
  r = RunApp("handpose-crossval", {"merge", P("array/folds/fold-00-s1"), P("array/folds/fold-01-s2"), P("array/folds/fold-02-s3"),
                                   "--report", P("merged"), "--no-figures"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const json merged = Results(dir_ / "merged");
  EXPECT_EQ(merged["results"], single["results"]);
  ASSERT_EQ(merged["folds"].size(), 3u);
  for (std::size_t k = 0; k < 3; ++k) EXPECT_EQ(merged["folds"][k]["networks"], single["folds"][k]["networks"]);
  EXPECT_EQ(merged["thesis"], single["thesis"]);
  // A folder of fold folders works too; a fold given twice does not.
  r = RunApp("handpose-crossval", {"merge", P("array/folds"), "--report", P("merged2"), "--no-figures"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(Results(dir_ / "merged2")["results"], single["results"]);
  r = RunApp("handpose-crossval", {"merge", P("array/folds/fold-00-s1"), P("array/folds/fold-00-s1"), "--report", P("m3")});
  EXPECT_EQ(r.exit_code, 1) << r.err;

  // Parallel fold processes give the same numbers.
  r = RunApp("handpose-crossval", Args(common, {"--report", P("jobs"), "--jobs", "3", "--threads", "3", "--no-figures"}));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.err.find("process"), std::string::npos) << r.err;
  EXPECT_EQ(Results(dir_ / "jobs")["results"], single["results"]);
}

TEST_F(CrossvalCli, TaskGroupingMode) {
  // 6 grasp classes, one of them rare; the first pass's confusion is co-clustered into 2 groups.
  io::GraspSamples s = testing::SyntheticGrasps({.subjects = 3, .objects = 1, .classes = 6, .repeats = 1, .gaze_noise_px = 12});
  int rare = 0;
  for (auto& l : s.label)
    if (l == 6 && rare++ >= 4) l = 0;
  io::WriteGraspSamples(dir_ / "tasks.h5", s);
  auto r = RunApp("handpose-crossval", {"grasp", "--data", P("tasks.h5"), "--split", "subject", "--networks", "centroid",
                                        "--cocluster-network", "centroid", "--min-class-frames", "10", "--cocluster-groups", "2",
                                        "--thesis-table", "6.5", "--no-figures", "--report", P("tasks")});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const json g = json::parse(testing::ReadText(dir_ / "tasks" / "grouping.json"));
  ASSERT_EQ(g["groups"].size(), 2u);
  std::size_t members = 0;
  for (const auto& grp : g["groups"]) members += grp["members"].size();
  EXPECT_EQ(members, 5u);  // grasp6 dropped
  const json res = Results(dir_ / "tasks");
  EXPECT_EQ(res["classes"], (json{"idle", "group1", "group2"}));
  EXPECT_NEAR(res["chance_error"].get<double>(), 1 - 1.0 / 3, 1e-12);
  EXPECT_EQ(res["extra"]["dropped_classes"], (json{"grasp6"}));
  EXPECT_TRUE(fs::exists(dir_ / "tasks" / "stage1" / "report" / "results.json"));
  EXPECT_EQ(Results(dir_ / "tasks" / "stage1" / "report")["classes"].size(), 6u);
  // Both passes as fold processes give the same report.
  r = RunApp("handpose-crossval", {"grasp", "--data", P("tasks.h5"), "--split", "subject", "--networks", "centroid",
                                   "--cocluster-network", "centroid", "--min-class-frames", "10", "--cocluster-groups", "2",
                                   "--thesis-table", "6.5", "--no-figures", "--report", P("tasks-jobs"), "--jobs", "2", "--threads", "2"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const json jobs = Results(dir_ / "tasks-jobs");
  EXPECT_EQ(jobs["results"], res["results"]);
  EXPECT_EQ(jobs["extra"]["cocluster_grouping"]["groups"], res["extra"]["cocluster_grouping"]["groups"]);
}

TEST_F(CrossvalCli, PlanThenFoldsThenMergeChecksThePlan) {
  // A config with a [grasp] table serves `plan grasp` as it serves `grasp`.
  testing::WriteText(dir_ / "run.toml", "[grasp]\nsplit = \"subject\"\nnetworks = [\"centroid\"]\nno-figures = true\n");
  auto r = RunApp("handpose-crossval", {"plan", "grasp", "--config", P("run.toml"), "--data", P("samples.h5"), "--report", P("p"), "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const json plan = json::parse(r.out);
  EXPECT_EQ(plan["num_folds"], 3);
  ASSERT_EQ(plan["plan"]["folds"].size(), 3u);
  EXPECT_EQ(plan["plan"]["folds"][1]["name"], "s2");
  const auto cmd = plan["plan"]["fold_command"].get<std::vector<std::string>>();
  EXPECT_EQ(std::count(cmd.begin(), cmd.end(), "env"), 1) << plan.dump();
  EXPECT_TRUE(fs::exists(dir_ / "p" / "folds.json"));
  EXPECT_FALSE(fs::exists(dir_ / "p" / "folds"));  // nothing ran
  r = RunApp("handpose-crossval", {"plan", "grasp", "--config", P("run.toml"), "--data", P("samples.h5"), "--report", P("p")});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(r.out, "3 folds: s1 s2 s3\n");
  // Folds 0 and 2 as a Slurm array would run them ($SLURM_ARRAY_TASK_ID), with the threads of the task.
  for (const char* k : {"0", "2"}) {
    ::setenv("SLURM_ARRAY_TASK_ID", k, 1);
    ::setenv("SLURM_CPUS_PER_TASK", "3", 1);
    r = RunApp("handpose-crossval", {"grasp", "--config", P("run.toml"), "--data", P("samples.h5"), "--report", P("p"), "--fold", "env"});
    ::unsetenv("SLURM_ARRAY_TASK_ID");
    ::unsetenv("SLURM_CPUS_PER_TASK");
    ASSERT_EQ(r.exit_code, 0) << r.err;
  }
  EXPECT_EQ(json::parse(testing::ReadText(dir_ / "p" / "folds" / "fold-02-s3" / "fold.json"))["info"]["threads"], 3);
  EXPECT_TRUE(fs::exists(dir_ / "p" / "folds" / "fold-00-s1" / "log.txt"));
  // A missing fold is an error naming it; --allow-incomplete merges and says so first.
  r = RunApp("handpose-crossval", {"merge", "--report", P("p")});
  EXPECT_EQ(r.exit_code, 1) << r.err;
  EXPECT_NE(r.err.find("s2 ("), std::string::npos) << r.err;
  EXPECT_EQ(r.err.find("s1 ("), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(dir_ / "p" / "results.json"));
  r = RunApp("handpose-crossval", {"merge", "--report", P("p"), "--allow-incomplete"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(testing::ReadText(dir_ / "p" / "report.md").rfind("**Incomplete report", 0), 0u);
  // The last fold, then the full merge equals the all-in-one run.
  r = RunApp("handpose-crossval", {"grasp", "--config", P("run.toml"), "--data", P("samples.h5"), "--report", P("p"), "--fold", "1"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  r = RunApp("handpose-crossval", {"merge", "--report", P("p")});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  r = RunApp("handpose-crossval", {"grasp", "--config", P("run.toml"), "--data", P("samples.h5"), "--report", P("one")});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const json merged = Results(dir_ / "p"), one = Results(dir_ / "one");
  EXPECT_EQ(merged["results"], one["results"]);
  EXPECT_EQ(merged["provenance"]["inputs"], one["provenance"]["inputs"]);
  // The same configuration but for the output folder.
  const auto other_report = [&](const std::string& c) { return std::regex_replace(c, std::regex("report = '[^']*'"), "report = 'R'"); };
  EXPECT_EQ(other_report(merged["provenance"]["config_toml"]), other_report(one["provenance"]["config_toml"]));
  EXPECT_EQ(other_report(testing::ReadText(dir_ / "p" / "config.toml")), other_report(testing::ReadText(dir_ / "one" / "config.toml")));
  EXPECT_NE(testing::ReadText(dir_ / "p" / "config.toml").find("split = 'subject'"), std::string::npos);
}

// Paths in a config file are relative to its folder: the same config run from two working
// directories gives the same numbers, and a configured path that does not exist is an error
// (it used to fall back to the built-in training configs without a word; issues 14 and 17).
TEST_F(CrossvalCli, ConfigPathsAreRelativeToTheConfigFile) {
  const fs::path bin = fs::absolute(testing::BinDir());
  ::setenv("HANDPOSE_BIN_DIR", bin.c_str(), 1);
  fs::create_directories(dir_ / "cfg" / "train");
  fs::create_directories(dir_ / "elsewhere");
  // A build without libtorch refuses the network when planning.
  const bool torch = RunApp("handpose-crossval", {"plan", "grasp", "--data", P("samples.h5"), "--split", "subject", "--networks",
                                                  "gaze", "--train-configs", (testing::SourceDir() / "configs" / "train").string(),
                                                  "--report", P("probe")}).exit_code == 0;
  std::string networks = "[\"centroid\"]";
  if (torch) {
    // A learning rate no built-in config has, to see that this file is the one used.
    std::string gaze = testing::ReadText(testing::SourceDir() / "experiments" / "configs" / "train" / "gaze.toml");
    gaze = std::regex_replace(gaze, std::regex("\nlearning_rate = [^\n]*"), "\nlearning_rate = 0.0123");
    testing::WriteText(dir_ / "cfg" / "train" / "gaze.toml", gaze);
    networks = "[\"centroid\", \"gaze\"]";
  }
  testing::WriteText(dir_ / "cfg" / "run.toml", "[grasp]\ndata = \"../samples.h5\"\ntrain-configs = \"train\"\nsplit = \"subject\"\n"
                                                "epochs = 1\nno-figures = true\nnetworks = " + networks + "\n");
  const fs::path cwd = fs::current_path();
  const fs::path from[2] = {dir_ / "elsewhere", dir_ / "cfg"};
  json results[2];
  for (int i = 0; i < 2; ++i) {
    const fs::path report = dir_ / ("from" + std::to_string(i));
    fs::current_path(from[i]);
    const auto r = RunApp("handpose-crossval", {"grasp", "--config", (dir_ / "cfg" / "run.toml").string(), "--report", report.string(), "--quiet"});
    fs::current_path(cwd);
    ASSERT_EQ(r.exit_code, 0) << r.err;
    results[i] = Results(report);
  }
  EXPECT_EQ(results[0]["results"], results[1]["results"]);
  if (torch) {
    // The configured file was used, not the built-in config.
    const std::string used = results[0]["folds"][0]["info"]["networks"]["gaze"]["config_toml"];
    EXPECT_NE(used.find("0.0123"), std::string::npos) << used;
    EXPECT_EQ(results[0]["folds"][0]["info"]["networks"]["gaze"]["epochs"], 1);
  }
  // A configured folder that does not exist, and one without the network's file.
  testing::WriteText(dir_ / "cfg" / "bad.toml", "[grasp]\ndata = \"../samples.h5\"\ngroups = \"nope.json\"\nsplit = \"subject\"\nnetworks = [\"centroid\"]\n");
  auto r = RunApp("handpose-crossval", {"grasp", "--config", (dir_ / "cfg" / "bad.toml").string(), "--report", P("bad")});
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_NE(r.err.find((dir_ / "cfg" / "nope.json").string()), std::string::npos) << r.err;
  if (torch) {
    testing::WriteText(dir_ / "cfg" / "bad2.toml", "[grasp]\ndata = \"../samples.h5\"\ntrain-configs = \"nope\"\nsplit = \"subject\"\nnetworks = [\"gaze\"]\n");
    r = RunApp("handpose-crossval", {"grasp", "--config", (dir_ / "cfg" / "bad2.toml").string(), "--report", P("bad")});
    EXPECT_EQ(r.exit_code, 2) << r.err;
    EXPECT_NE(r.err.find((dir_ / "cfg" / "nope").string()), std::string::npos) << r.err;
    r = RunApp("handpose-crossval", {"grasp", "--data", P("samples.h5"), "--split", "subject", "--networks", "hand",
                                     "--train-configs", (dir_ / "cfg" / "train").string(), "--report", P("bad2")});
    EXPECT_EQ(r.exit_code, 2) << r.err;
    EXPECT_NE(r.err.find("hand.toml"), std::string::npos) << r.err;
  }
  ::unsetenv("HANDPOSE_BIN_DIR");
}

// --submit slurm --dry-run writes the two scripts from the plan and prints the sbatch
// commands; the array's command is this one with --fold env and without the submission options.
TEST_F(CrossvalCli, SubmitSlurmDryRun) {
  auto r = RunApp("handpose-crossval", {"grasp", "--data", P("samples.h5"), "--split", "subject", "--networks", "centroid",
                                        "--no-figures", "--report", P("s"), "--submit", "slurm", "--dry-run", "--partition", "short",
                                        "--time", "01:00:00", "--sbatch-arg=--qos=normal", "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const json j = json::parse(r.out);
  EXPECT_EQ(j["num_folds"], 3);
  EXPECT_EQ(j["folds_job_id"], "");
  const std::string folds = testing::ReadText(dir_ / "s" / "slurm" / "folds.sbatch");
  EXPECT_NE(folds.find("#SBATCH --array=0-2"), std::string::npos) << folds;
  EXPECT_NE(folds.find("#SBATCH --partition=short"), std::string::npos) << folds;
  EXPECT_NE(folds.find("#SBATCH --qos=normal"), std::string::npos) << folds;
  EXPECT_NE(folds.find("--fold env"), std::string::npos) << folds;
  EXPECT_EQ(folds.find("--submit"), std::string::npos) << folds;
  EXPECT_EQ(folds.find("--dry-run"), std::string::npos) << folds;
  EXPECT_EQ(folds.find("--partition short"), std::string::npos) << folds;
  EXPECT_NE(testing::ReadText(dir_ / "s" / "slurm" / "merge.sbatch").find("merge --report"), std::string::npos);
  EXPECT_FALSE(fs::exists(dir_ / "s" / "folds"));  // nothing ran
  // Without sbatch on PATH a real submission is a usage error that says so.
  const std::string path = std::getenv("PATH") ? std::getenv("PATH") : "";
  ::setenv("PATH", "/nonexistent", 1);
  r = RunApp("handpose-crossval", {"grasp", "--data", P("samples.h5"), "--split", "subject", "--networks", "centroid",
                                   "--no-figures", "--report", P("s2"), "--submit", "slurm"});
  ::setenv("PATH", path.c_str(), 1);
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_NE(r.err.find("sbatch"), std::string::npos) << r.err;
}

}  // namespace HANDPOSE_TEST_FILE_ID
}  // namespace
}  // namespace handpose::eval
