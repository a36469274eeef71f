// Submission to a real Slurm: scripts/slurm-local starts a one-node cluster (munged,
// slurmctld, slurmd) for this test binary alone, the fold array and its afterok merge
// go through sbatch, and job states are read back with scontrol (there is no
// slurmdbd, hence no sacct). First with trivial fold commands (quoting, working folder,
// logs, cancel + resubmit of one index), then the real experiments: a grasp
// cross-validation of all three networks (2 epochs, toy 8 px frames) and an estimation
// --loto, each compared number by number with the same run in one process; one grasp
// task is cancelled mid-training and resubmitted alone, and merge refuses a deleted fold.
// The cluster is stopped at the end by a watchdog process that outlives a crash of this
// one. Skips only where Slurm cannot be installed (slurm-local exits 77). Label: slurm.
#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <functional>
#include <map>
#include <regex>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "../estimation/synthetic_session.hpp"
#include "../prediction/toy_grasps.hpp"
#include "handpose/core/error.hpp"
#include "handpose/core/provenance.hpp"
#include "handpose/estimation/session_file.hpp"
#include "handpose/experiment/predictors.hpp"
#include "handpose/experiment/slurm.hpp"
#include "handpose/io/grasp_samples.hpp"
#include "testing/testing.hpp"

namespace handpose::experiment {
namespace {
namespace HANDPOSE_TEST_FILE_ID {
namespace fs = std::filesystem;
using nlohmann::json;
using handpose::testing::ReadText;
using handpose::testing::RunProcess;
using handpose::testing::SourceDir;
using handpose::testing::TempDir;

class LocalSlurm : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    // Short and private: munge's socket path has a length limit, and a cluster of
    // another checkout or of the user (build/slurm-local) is left alone.
    dir_ = fs::temp_directory_path() / ("handpose-slurm-" + std::to_string(::getpid()));
    ::setenv("HANDPOSE_SLURM_DIR", dir_.c_str(), 1);
    script_ = (SourceDir() / "scripts" / "slurm-local").string();
    auto r = RunProcess({"/bin/bash", script_, "start"});
    if (r.exit_code == 77) {
      skip_ = "Slurm cannot be installed here (scripts/slurm-local start exit 77): " + r.err;
      return;
    }
    if (r.exit_code != 0) {  // e.g. two clusters raced for one port: once more
      RunProcess({"/bin/bash", script_, "stop"});
      r = RunProcess({"/bin/bash", script_, "start"});
    }
    if (r.exit_code != 0) {
      error_ = "scripts/slurm-local start failed (exit " + std::to_string(r.exit_code) + "):\n" + r.out + r.err;
      RunProcess({"/bin/bash", script_, "stop"});
      return;
    }
    ::setenv("SLURM_CONF", (dir_ / "etc" / "slurm.conf").c_str(), 1);
    StartWatchdog();
  }

  static void TearDownTestSuite() {
    if (watchdog_ <= 0) return;
    // A job still running at the end: stop must end it too, not only the daemons.
    const fs::path pid_file = dir_ / "leftover.pid";
    const auto job = RunProcess({"/usr/bin/sbatch", "--parsable", "--output=/dev/null",
                                 "--wrap", "echo $$ > " + pid_file.string() + "; exec sleep 600"});
    EXPECT_EQ(job.exit_code, 0) << job.err;
    EXPECT_TRUE(WaitFor([&] { return fs::exists(pid_file) && !ReadText(pid_file).empty(); }, 60));
    const std::string job_pid = fs::exists(pid_file) ? ReadText(pid_file) : "";
    ::close(watchdog_pipe_);  // the watchdog sees EOF and stops the cluster
    int status = 0;
    ::waitpid(watchdog_, &status, 0);
    watchdog_ = -1;
    if (!job_pid.empty()) {
      const fs::path proc = "/proc/" + job_pid.substr(0, job_pid.find('\n'));
      EXPECT_FALSE(fs::exists(proc)) << "the running job's process survived stop: " << proc;
    }
    const auto after = RunProcess({"/bin/bash", script_, "status"});
    EXPECT_EQ(after.exit_code, 3) << "daemons still running after stop:\n" << after.out;
    std::error_code ec;
    fs::remove_all(dir_, ec);
  }

  // A child in its own session that blocks on a pipe only this process holds; when
  // this process ends (normally, by a crash or by ctest's timeout kill) it stops the
  // cluster and removes its folder. The pipe is close-on-exec so no job or sbatch
  // inherits it.
  static void StartWatchdog() {
    int fds[2];
    ASSERT_EQ(::pipe2(fds, O_CLOEXEC), 0);
    const pid_t pid = ::fork();
    ASSERT_GE(pid, 0);
    if (pid == 0) {
      ::setsid();
      ::signal(SIGINT, SIG_IGN);
      ::close(fds[1]);
      char c;
      while (::read(fds[0], &c, 1) > 0) {
      }
      const int null = ::open("/dev/null", O_RDWR);
      ::dup2(null, 0);
      ::dup2(null, 1);
      ::execl("/bin/bash", "bash", "-c", "bash \"$0\" stop; rm -rf \"$1\"", script_.c_str(), dir_.c_str(),
              static_cast<char*>(nullptr));
      ::_exit(127);
    }
    ::close(fds[0]);
    watchdog_ = pid;
    watchdog_pipe_ = fds[1];
  }

  void SetUp() override {
    if (!skip_.empty()) GTEST_SKIP() << skip_;
    ASSERT_TRUE(error_.empty()) << error_;
  }

  // Array task (or job) -> JobState, from scontrol; -1 for a job that is no array.
  static std::map<int, std::string> JobStates(const std::string& job_id) {
    const auto r = RunProcess({"/usr/bin/scontrol", "show", "job", "-o", job_id});
    std::map<int, std::string> states;
    std::istringstream lines(r.out);
    std::string line;
    static const std::regex state_re(R"((?:^| )JobState=(\S+))"), task_re(R"((?:^| )ArrayTaskId=(\d+)( |$))");
    while (std::getline(lines, line)) {
      std::smatch m;
      if (!std::regex_search(line, m, state_re)) continue;
      const std::string state = m[1];
      std::smatch t;
      states[std::regex_search(line, t, task_re) ? std::stoi(t[1]) : -1] = state;
    }
    return states;
  }

  static bool Terminal(const std::string& state) {
    return state != "PENDING" && state != "RUNNING" && state != "CONFIGURING" && state != "COMPLETING" &&
           state != "SUSPENDED" && state != "REQUEUED" && state != "RESIZING";
  }

  // Waits until every task of the job has ended; its states, or empty on timeout.
  static std::map<int, std::string> WaitForJob(const std::string& job_id, double timeout_s) {
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
    while (std::chrono::steady_clock::now() < deadline) {
      const auto states = JobStates(job_id);
      bool done = !states.empty();
      for (const auto& [task, state] : states) done = done && Terminal(state);
      if (done) return states;
      std::this_thread::sleep_for(std::chrono::milliseconds(250));
    }
    ADD_FAILURE() << "job " << job_id << " not finished after " << timeout_s << " s:\n"
                  << RunProcess({"/usr/bin/squeue", "-r"}).out
                  << RunProcess({"/usr/bin/scontrol", "show", "job", job_id}).out;
    return {};
  }

  static bool WaitFor(const std::function<bool()>& condition, double timeout_s) {
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
    while (std::chrono::steady_clock::now() < deadline) {
      if (condition()) return true;
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
    return false;
  }

  static inline fs::path dir_;
  static inline std::string script_;
  static inline std::string skip_;
  static inline std::string error_;
  static inline pid_t watchdog_ = -1;
  static inline int watchdog_pipe_ = -1;
};

constexpr int kFolds = 4;

// A fold that works in steps and checkpoints after each ("k sum" in progress), like a
// training fold with resume: rerun after a cancel, it continues from the checkpoint.
// Its result is sum_{k=1..steps} (index+1)*k; it also records what it was given.
const char* const kFoldScript = R"(
set -eu
dir=$1; steps=$2; step_s=$3; marker=$4
i=$SLURM_ARRAY_TASK_ID
d="$dir/folds/fold-0$i"
mkdir -p "$d"
k=0; sum=0
if [ -f "$d/progress" ]; then read -r k sum < "$d/progress"; echo "resumed at step $k"; fi
touch "$d/started"
while [ "$k" -lt "$steps" ]; do
  sleep "$step_s"
  k=$((k + 1)); sum=$((sum + (i + 1) * k))
  echo "$k $sum" > "$d/progress.tmp" && mv "$d/progress.tmp" "$d/progress"
done
printf '%s\n%s\n%s\n' "$PWD" "${SLURM_CPUS_PER_TASK:-unset}" "$marker" > "$d/env"
echo "$sum" > "$d/result.tmp" && mv "$d/result.tmp" "$d/result"
)";

// Refuses to merge while a fold has no result, as the real merge does.
const char* const kMergeScript = R"(
set -eu
dir=$1; n=$2; total=0
for ((i = 0; i < n; i++)); do
  f="$dir/folds/fold-0$i/result"
  [ -f "$f" ] || { echo "fold $i has no result" >&2; exit 1; }
  total=$((total + $(cat "$f")))
done
echo "$total" > "$dir/merged.tmp" && mv "$dir/merged.tmp" "$dir/merged"
)";

long ExpectedTotal(int steps) {
  long total = 0;
  for (int i = 0; i < kFolds; ++i)
    for (int k = 1; k <= steps; ++k) total += (i + 1) * k;
  return total;
}

struct CvRun {
  TempDir tmp;
  fs::path out;  // a blank and a '%' on the way, to exercise the #SBATCH quoting
  std::vector<std::string> names;
  std::vector<std::string> fold_command, merge_command;
  const std::string marker = "it's \"$HOME\" `x` 100%";
  CvRun(int steps, double step_s) : out(tmp / "cv run %1") {
    for (int i = 0; i < kFolds; ++i) names.push_back("fold-0" + std::to_string(i) + "-env" + std::to_string(i));
    fold_command = {"/bin/bash", "-c", kFoldScript, "fold", out.string(), std::to_string(steps),
                    std::to_string(step_s), marker, "--fold", "env"};
    merge_command = {"/bin/bash", "-c", kMergeScript, "merge", out.string(), std::to_string(kFolds)};
  }
  fs::path Fold(int i) const { return out / "folds" / ("fold-0" + std::to_string(i)); }
};

TEST_F(LocalSlurm, ArrayThenAfterokMergeGivesTheClosedFormTotal) {
  CvRun run(/*steps=*/4, /*step_s=*/0.2);
  SlurmOptions o;
  o.cpus_per_task = 1;
  const auto sub = SubmitToSlurm(run.out, run.names, run.fold_command, run.merge_command, o);
  ASSERT_FALSE(sub.folds_job_id.empty());
  ASSERT_FALSE(sub.merge_job_id.empty());
  EXPECT_NE(sub.folds_job_id, sub.merge_job_id);

  const auto merge = WaitForJob(sub.merge_job_id, 120);
  ASSERT_EQ(merge.size(), 1u);
  EXPECT_EQ(merge.begin()->second, "COMPLETED") << ReadText(sub.scripts.logs / "merge.out");
  const auto folds = JobStates(sub.folds_job_id);
  ASSERT_EQ(folds.size(), static_cast<size_t>(kFolds)) << "one array task per fold";
  for (const auto& [task, state] : folds) EXPECT_EQ(state, "COMPLETED") << "task " << task;

  EXPECT_EQ(std::stol(ReadText(run.out / "merged")), ExpectedTotal(4));
  for (int i = 0; i < kFolds; ++i) {
    // Ran where it was submitted from, with the cores asked for and the argument intact.
    EXPECT_EQ(ReadText(run.Fold(i) / "env"), fs::current_path().string() + "\n1\n" + run.marker + "\n");
    const std::string log = ReadText(sub.scripts.logs / ("fold-0" + std::to_string(i) + ".out"));
    EXPECT_NE(log.find("handpose: fold " + std::to_string(i) + " (" + run.names[i] + ") as job " +
                       sub.folds_job_id + "_" + std::to_string(i)),
              std::string::npos)
        << log;
  }
  EXPECT_NE(ReadText(sub.scripts.logs / "merge.out").find("handpose: merge as job " + sub.merge_job_id),
            std::string::npos);
}

TEST_F(LocalSlurm, ACancelledTaskResubmittedAloneResumesToTheSameTotal) {
  constexpr int kSteps = 10;
  CvRun run(kSteps, 0.4);
  SlurmOptions o;
  const auto sub = SubmitToSlurm(run.out, run.names, run.fold_command, run.merge_command, o);
  const int victim = 1;
  // Mid-run: started and checkpointed at least twice, far from its last step.
  ASSERT_TRUE(WaitFor([&] { return fs::exists(run.Fold(victim) / "progress") &&
                                   std::stoi(ReadText(run.Fold(victim) / "progress")) >= 2; },
                      60))
      << "fold " << victim << " never got going";
  const auto cancel = RunProcess({"/usr/bin/scancel", sub.folds_job_id + "_" + std::to_string(victim)});
  ASSERT_EQ(cancel.exit_code, 0) << cancel.err;

  const auto folds = WaitForJob(sub.folds_job_id, 120);
  ASSERT_EQ(folds.size(), static_cast<size_t>(kFolds));
  for (const auto& [task, state] : folds) EXPECT_EQ(state, task == victim ? "CANCELLED" : "COMPLETED") << task;
  // afterok can no longer be met: the merge is removed from the queue rather than
  // left pending forever.
  const auto merge = WaitForJob(sub.merge_job_id, 60);
  ASSERT_EQ(merge.size(), 1u);
  EXPECT_EQ(merge.begin()->second, "CANCELLED");
  EXPECT_FALSE(fs::exists(run.out / "merged"));
  EXPECT_FALSE(fs::exists(run.Fold(victim) / "result"));
  const int checkpoint = std::stoi(ReadText(run.Fold(victim) / "progress"));
  EXPECT_LT(checkpoint, kSteps) << "the cancel did not land mid-run";

  const auto again = SubmitSlurmScripts(sub.scripts, o, std::to_string(victim));
  const auto merge2 = WaitForJob(again.merge_job_id, 120);
  ASSERT_EQ(merge2.size(), 1u);
  EXPECT_EQ(merge2.begin()->second, "COMPLETED") << ReadText(sub.scripts.logs / "merge.out");
  const auto rerun = JobStates(again.folds_job_id);
  ASSERT_EQ(rerun.size(), 1u) << "only the cancelled index is resubmitted";
  EXPECT_EQ(rerun.begin()->first, victim);
  EXPECT_EQ(rerun.begin()->second, "COMPLETED");

  EXPECT_EQ(std::stol(ReadText(run.out / "merged")), ExpectedTotal(kSteps));
  // The log keeps both attempts (append), and the second resumed from the checkpoint.
  const std::string log = ReadText(sub.scripts.logs / "fold-01.out");
  EXPECT_NE(log.find("as job " + sub.folds_job_id + "_1"), std::string::npos) << log;
  EXPECT_NE(log.find("as job " + again.folds_job_id + "_1"), std::string::npos) << log;
  EXPECT_NE(log.find("resumed at step " + std::to_string(checkpoint)), std::string::npos) << log;
}

TEST_F(LocalSlurm, StartAgainIsANoOpAndStatusSeesTheIdleNode) {
  const auto again = RunProcess({"/bin/bash", script_, "start"});
  EXPECT_EQ(again.exit_code, 0) << again.err;
  EXPECT_NE(again.out.find("already running"), std::string::npos) << again.out;
  const auto status = RunProcess({"/bin/bash", script_, "status"});
  EXPECT_EQ(status.exit_code, 0) << status.out << status.err;
  for (const std::string word : {"munged running", "slurmctld running", "slurmd running", "local*", "handpose-node"})
    EXPECT_NE(status.out.find(word), std::string::npos) << word << " in\n" << status.out;
}

TEST_F(LocalSlurm, SbatchRefusingAJobIsAnErrorWithItsMessage) {
  CvRun run(1, 0);
  SlurmOptions o;
  o.partition = "no-such-partition";
  try {
    SubmitToSlurm(run.out, run.names, run.fold_command, run.merge_command, o);
    FAIL() << "sbatch accepted an unknown partition";
  } catch (const IoError& e) {
    EXPECT_NE(std::string(e.what()).find("Invalid partition name specified"), std::string::npos) << e.what();
  }
}

// ---- The real experiments: handpose-crossval folds as array tasks, its merge as the
// dependent job, against the same run done in one process ----

// What legitimately differs between two runs of one experiment: when and by which command
// it ran and wall-clock seconds.
json Strip(json j) {
  if (j.is_object()) {
    for (const char* k : {"created_utc", "command_line", "seconds", "cpu_seconds", "train_seconds", "fold_runs",
                          "seconds_before_resume", "resumed"})
      j.erase(k);
    for (auto& [key, value] : j.items()) value = Strip(value);
  } else if (j.is_array()) {
    for (auto& v : j) v = Strip(v);
  }
  return j;
}

// Every number of `got` equals `want`'s at the same place (exactly: same seed and threads
// give the same bits); counts the numbers compared, so an empty comparison cannot pass.
void CompareNumbers(const json& want, const json& got, const std::string& where, int* numbers,
                    int* differences) {
  if (want.is_number() && got.is_number()) {
    ++*numbers;
    if (want.get<double>() != got.get<double>() && ++*differences <= 10)
      ADD_FAILURE() << where << ": in one process " << want.dump() << ", through Slurm " << got.dump();
    return;
  }
  if (want.type() != got.type()) {
    ADD_FAILURE() << where << ": in one process " << want.dump().substr(0, 200) << ", through Slurm "
                  << got.dump().substr(0, 200);
    ++*differences;
    return;
  }
  if (want.is_object()) {
    for (const auto& [key, value] : want.items()) {
      if (!got.contains(key)) {
        ADD_FAILURE() << where << "/" << key << " missing through Slurm";
        ++*differences;
      } else {
        CompareNumbers(value, got[key], where + "/" + key, numbers, differences);
      }
    }
    for (const auto& [key, value] : got.items())
      if (!want.contains(key)) {
        ADD_FAILURE() << where << "/" << key << " only through Slurm";
        ++*differences;
      }
  } else if (want.is_array()) {
    if (want.size() != got.size()) {
      ADD_FAILURE() << where << ": " << want.size() << " entries in one process, " << got.size() << " through Slurm";
      ++*differences;
      return;
    }
    for (size_t i = 0; i < want.size(); ++i)
      CompareNumbers(want[i], got[i], where + "[" + std::to_string(i) + "]", numbers, differences);
  } else if (want != got) {
    ADD_FAILURE() << where << ": in one process " << want.dump() << ", through Slurm " << got.dump();
    ++*differences;
  }
}

json ReadJson(const fs::path& p) { return json::parse(ReadText(p)); }

class SlurmCrossval : public LocalSlurm {
 protected:
  void SetUp() override {
    LocalSlurm::SetUp();
    if (IsSkipped() || HasFatalFailure()) return;
    if (!fs::exists(Tool())) GTEST_SKIP() << "handpose-crossval not built";
  }
  static fs::path Tool() { return handpose::testing::BinDir() / "handpose-crossval"; }

  static handpose::testing::ProcessResult Crossval(const std::vector<std::string>& args) {
    std::vector<std::string> argv{Tool().string()};
    argv.insert(argv.end(), args.begin(), args.end());
    return RunProcess(argv);
  }

  // `handpose-crossval plan ARGS` sizes the array and names the folds; each array task runs
  // `handpose-crossval ARGS --fold env` and the merge is the plan's merge command.
  static SlurmSubmission PlanAndSubmit(const std::vector<std::string>& run_args, const SlurmOptions& o,
                                       json* plan_out = nullptr) {
    std::vector<std::string> args = {"plan"};
    args.insert(args.end(), run_args.begin(), run_args.end());
    args.push_back("--json");
    const auto r = Crossval(args);
    EXPECT_EQ(r.exit_code, 0) << r.err;
    const json plan = json::parse(r.out).at("plan");
    std::vector<std::string> names;
    for (const auto& f : plan.at("folds")) names.push_back(f.at("name").get<std::string>());
    if (plan_out) *plan_out = plan;
    std::vector<std::string> fold_command = {Tool().string()};
    fold_command.insert(fold_command.end(), run_args.begin(), run_args.end());
    fold_command.insert(fold_command.end(), {"--fold", "env"});
    return SubmitToSlurm(plan.at("report").get<std::string>(), names, fold_command,
                         plan.at("merge_command").get<std::vector<std::string>>(), o);
  }

  // The two runs differ in their report folder only; it is named in the configuration, so
  // the Slurm run's folder is read as the in-process one's.
  static std::string SameFolder(std::string text, const fs::path& slurm, const fs::path& in_process) {
    const std::string from = slurm.string(), to = in_process.string();
    for (size_t at = text.find(from); at != std::string::npos; at = text.find(from, at + to.size()))
      text.replace(at, from.size(), to);
    return text;
  }

  static void ExpectSameResults(const fs::path& in_process, const fs::path& slurm, int min_numbers) {
    int numbers = 0, differences = 0;
    const json got = json::parse(SameFolder(ReadText(slurm / "results.json"), slurm, in_process));
    CompareNumbers(Strip(ReadJson(in_process / "results.json")), Strip(got), "results.json", &numbers, &differences);
    EXPECT_EQ(differences, 0);
    EXPECT_GE(numbers, min_numbers) << "too few numbers compared";
    std::printf("%s vs %s: %d numbers of results.json compared, %d differ\n", in_process.filename().c_str(),
                slurm.filename().c_str(), numbers, differences);
    EXPECT_EQ(ReadText(in_process / "config.toml"), SameFolder(ReadText(slurm / "config.toml"), slurm, in_process));
  }

  static fs::path FoldDirOf(const json& plan, int index) {
    return plan.at("folds").at(static_cast<size_t>(index)).at("dir").get<std::string>();
  }
};

// Tiny training configs for the three networks on 8 px toy frames (tests/prediction).
void WriteTinyTrainConfigs(const fs::path& dir) {
  const std::string common =
      "sequence_length = 4\nlstm_hidden = 8\ndense = [8]\nbatch_size = 8\nlearning_rate = 0.05\nepochs = 2\n";
  const std::string images = "image_size = 8\nsmall_channels = [4]\npixel_scale = 0.015625\n";
  handpose::testing::WriteText(dir / "gaze.toml", "network = \"gaze\"\n" + common);
  handpose::testing::WriteText(dir / "hand.toml", "network = \"hand\"\n" + common + images);
  handpose::testing::WriteText(dir / "combined.toml", "network = \"combined\"\n" + common + images);
}

TEST_F(SlurmCrossval, GraspFoldsThroughSlurmEqualTheOneProcessRunAndSurviveACancel) {
  try {
    FindPredictor("combined");
  } catch (const UsageError&) {
    GTEST_SKIP() << "built without libtorch (HANDPOSE_WITH_TORCH=OFF): no networks to train";
  }
  TempDir tmp;
  handpose::testing::ToyOptions toy;
  toy.classes = 2;
  // Enough frames that a fold trains for seconds: the cancel below must land inside it.
  toy.trials_per_class = 12;
  toy.frames = 120;
  toy.grasp_begin = 30;
  toy.grasp_end = 90;
  toy.images = true;
  toy.image_side = 8;
  toy.subjects = 3;
  io::WriteGraspSamples(tmp / "samples.h5", handpose::testing::ToyGrasps(toy));
  WriteTinyTrainConfigs(tmp / "train");
  const auto args = [&](const std::string& report) {
    return std::vector<std::string>{"grasp", "--data", (tmp / "samples.h5").string(), "--split", "subject",
                                    "--networks", "hand,gaze,combined", "--epochs", "2", "--train-configs",
                                    (tmp / "train").string(), "--seed", "5", "--threads", "1", "--no-figures",
                                    "--report", (tmp / report).string()};
  };
  auto one = args("one-process");
  one.push_back("--json");
  const auto r = Crossval(one);
  ASSERT_EQ(r.exit_code, 0) << r.err;

  SlurmOptions o;
  json plan;
  const auto sub = PlanAndSubmit(args("slurm"), o, &plan);
  ASSERT_EQ(sub.scripts.fold_count, 3);
  const auto merge = WaitForJob(sub.merge_job_id, 300);
  ASSERT_EQ(merge.size(), 1u);
  ASSERT_EQ(merge.begin()->second, "COMPLETED") << ReadText(sub.scripts.logs / "merge.out");
  for (const auto& [task, state] : JobStates(sub.folds_job_id)) EXPECT_EQ(state, "COMPLETED") << task;
  ExpectSameResults(tmp / "one-process", tmp / "slurm", 50);

  // Cancel one array task while it trains, resubmit that index alone: the same result.
  json plan2;
  const auto sub2 = PlanAndSubmit(args("cancelled"), o, &plan2);
  const int victim = 1;
  const fs::path victim_dir = FoldDirOf(plan2, victim);
  ASSERT_TRUE(WaitFor([&] {
    if (!fs::exists(victim_dir / "models")) return false;
    for (const auto& e : fs::recursive_directory_iterator(victim_dir / "models"))
      if (e.path().filename() == "train_state.json") return true;
    return false;
  }, 240)) << "fold " << victim << " never started training";
  ASSERT_FALSE(fs::exists(victim_dir / "DONE")) << "fold finished before the cancel; make it longer";
  ASSERT_EQ(RunProcess({"/usr/bin/scancel", sub2.folds_job_id + "_" + std::to_string(victim)}).exit_code, 0);
  const auto folds2 = WaitForJob(sub2.folds_job_id, 300);
  EXPECT_EQ(folds2.at(victim), "CANCELLED");
  EXPECT_EQ(WaitForJob(sub2.merge_job_id, 60).begin()->second, "CANCELLED");
  EXPECT_FALSE(fs::exists(victim_dir / "DONE"));
  EXPECT_FALSE(fs::exists(tmp / "cancelled" / "results.json"));
  const auto again = SubmitSlurmScripts(sub2.scripts, o, std::to_string(victim));
  const auto merge3 = WaitForJob(again.merge_job_id, 300);
  ASSERT_EQ(merge3.size(), 1u);
  ASSERT_EQ(merge3.begin()->second, "COMPLETED") << ReadText(sub2.scripts.logs / "merge.out");
  ExpectSameResults(tmp / "one-process", tmp / "cancelled", 50);
  // Both attempts in the task's log: the cancelled one, and the rerun resuming its training.
  const std::string log = ReadText(sub2.scripts.logs / "fold-01.out");
  EXPECT_NE(log.find("as job " + sub2.folds_job_id + "_1 "), std::string::npos) << log;
  EXPECT_NE(log.find("CANCELLED"), std::string::npos) << log;
  EXPECT_NE(log.find("as job " + again.folds_job_id + "_1 "), std::string::npos) << log;
  EXPECT_NE(log.find("resuming"), std::string::npos) << log;

  // A fold folder gone: merge refuses and names it.
  const fs::path gone = FoldDirOf(plan, 2);
  fs::remove_all(gone);
  const auto refused = RunProcess(plan.at("merge_command").get<std::vector<std::string>>());
  EXPECT_EQ(refused.exit_code, 1) << refused.out << refused.err;
  EXPECT_NE(refused.err.find(plan.at("folds")[2].at("name").get<std::string>()), std::string::npos) << refused.err;
}

TEST_F(SlurmCrossval, EstimationLeaveOneTrialOutThroughSlurmEqualsTheOneProcessRun) {
  TempDir tmp;
  const auto model = estimation::test::LoadHand(SourceDir());
  estimation::test::SyntheticOptions s;
  s.trials = 20;  // every finger combination twice: leaving one trial out keeps it in training
  s.frames_per_trial = 12;
  estimation::WriteSession(tmp / "train.h5", estimation::test::MakeSyntheticSession(model, s), Provenance{});
  const auto args = [&](const std::string& report) {
    return std::vector<std::string>{"estimation", "--train", (tmp / "train.h5").string(), "--loto",
                                    "--hand-model", (SourceDir() / "configs/hand/default-48dof.toml").string(),
                                    "--methods", "quadratic", "nn", "pcb_ik", "--pcb-iterations", "10",
                                    "--timing-repeats", "0", "--trace-iterations", "5", "--seed", "3",
                                    "--threads", "1", "--report", (tmp / report).string()};
  };
  const auto r = Crossval(args("one-process"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto sub = PlanAndSubmit(args("slurm"), SlurmOptions{});
  EXPECT_EQ(sub.scripts.fold_count, 20);
  const auto merge = WaitForJob(sub.merge_job_id, 300);
  ASSERT_EQ(merge.size(), 1u);
  ASSERT_EQ(merge.begin()->second, "COMPLETED") << ReadText(sub.scripts.logs / "merge.out");
  ExpectSameResults(tmp / "one-process", tmp / "slurm", 50);
}

}  // namespace HANDPOSE_TEST_FILE_ID
}  // namespace
}  // namespace handpose::experiment
