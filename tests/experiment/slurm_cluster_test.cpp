// Submission to a real Slurm: scripts/slurm-local starts a one-node cluster (munged,
// slurmctld, slurmd) for this test binary alone, the fold array and its afterok merge
// go through sbatch, and job states are read back with scontrol (there is no
// slurmdbd, hence no sacct). The cluster is stopped at the end by a watchdog process
// that outlives a crash of this one. Skips only where Slurm cannot be installed
// (slurm-local exits 77). ctest label: slurm.
#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <functional>
#include <map>
#include <regex>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "handpose/core/error.hpp"
#include "handpose/experiment/slurm.hpp"
#include "testing/testing.hpp"

namespace handpose::experiment {
namespace {
namespace fs = std::filesystem;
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

}  // namespace
}  // namespace handpose::experiment
