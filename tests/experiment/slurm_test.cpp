// The Slurm scripts without a cluster: their text, their quoting (checked by running
// them with the real bash, which is the parser that matters), dry runs, and the
// errors for a missing or failing sbatch. Submission to a running cluster is in
// slurm_cluster_test.cpp.
#include "handpose/experiment/slurm.hpp"

#include <unistd.h>

#include <cstdlib>
#include <optional>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "handpose/core/error.hpp"
#include "handpose/experiment/plan.hpp"
#include "testing/testing.hpp"

namespace handpose::experiment {
namespace {
namespace HANDPOSE_TEST_FILE_ID {
namespace fs = std::filesystem;
using handpose::testing::ReadText;
using handpose::testing::RunProcess;
using handpose::testing::TempDir;

// Sets (or with nullopt unsets) an environment variable for one scope.
class ScopedEnv {
 public:
  ScopedEnv(const char* name, std::optional<std::string> value) : name_(name) {
    if (const char* old = std::getenv(name)) old_ = old;
    if (value)
      ::setenv(name, value->c_str(), 1);
    else
      ::unsetenv(name);
  }
  ~ScopedEnv() {
    if (old_)
      ::setenv(name_, old_->c_str(), 1);
    else
      ::unsetenv(name_);
  }
  ScopedEnv(const ScopedEnv&) = delete;
  ScopedEnv& operator=(const ScopedEnv&) = delete;

 private:
  const char* name_;
  std::optional<std::string> old_;
};

// Words that break naive quoting: blanks, both quotes, expansions, globs, a newline,
// a leading dash, an empty word, a NAME=VALUE, non-ASCII.
const std::vector<std::string> kHostileWords = {
    "plain", "two words", "it's", "say \"hi\"", "$HOME", "${PATH}", "`id`", "$(id)",
    "back\\slash", "*", "?", "~", "a\nb", "tab\there", "-n", "!", "semi;colon|pipe&amp>x<y",
    "", "a=b", "Grüße", "'", "''", "100%"};

std::vector<std::string> SplitNul(const std::string& s) {
  std::vector<std::string> out;
  size_t start = 0;
  for (size_t i = 0; i < s.size(); ++i) {
    if (s[i] == '\0') {
      out.push_back(s.substr(start, i - start));
      start = i + 1;
    }
  }
  return out;
}

TEST(ShellQuote, BashReadsBackEveryWordUnchanged) {
  std::vector<std::string> argv = {"printf", "%s\\0"};
  argv.insert(argv.end(), kHostileWords.begin(), kHostileWords.end());
  const auto r = RunProcess({"/bin/bash", "-c", ShellJoin(argv)});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(SplitNul(r.out), kHostileWords);
}

TEST(ShellQuote, SafeWordsStayReadableAndOthersAreQuoted) {
  EXPECT_EQ(ShellQuote("--fold"), "--fold");
  EXPECT_EQ(ShellQuote("/a/b-c_d.e:f,g@h%i+j=k"), "/a/b-c_d.e:f,g@h%i+j=k");
  EXPECT_EQ(ShellQuote(""), "''");
  EXPECT_EQ(ShellQuote("a b"), "'a b'");
  EXPECT_EQ(ShellQuote("it's"), "'it'\\''s'");
  // A bare NAME=VALUE first word would be an assignment to bash, not the program.
  EXPECT_EQ(ShellJoin({"A=1", "B=2"}), "'A=1' B=2");
  const auto r = RunProcess({"/bin/bash", "-c", ShellJoin({"A=1", "x"}) + " 2>&1; echo $?"});
  EXPECT_NE(r.out.find("127"), std::string::npos) << "ran as a command, not set as a variable: " << r.out;
}

struct Case {
  TempDir tmp;
  fs::path out_dir = tmp / "run dir %x";  // a blank and a '%' in the output folder
  fs::path capture = tmp / "argv.bin";
  std::vector<std::string> names = {"fold-00-env a", "fold-01-env b", "fold-02-it's"};
  std::vector<std::string> fold_args;
  std::vector<std::string> fold_command;
  std::vector<std::string> merge_command;
  Case() {
    // The fold "program" writes the argv it received, NUL-separated, so the test sees
    // exactly what reached it through sbatch's shell.
    fold_args = kHostileWords;
    fold_args.insert(fold_args.end(), {"--fold", "env"});
    fold_command = {"/bin/bash", "-c", "out=$1; shift; printf '%s\\0' \"$@\" > \"$out\"", "fold",
                    capture.string()};
    fold_command.insert(fold_command.end(), fold_args.begin(), fold_args.end());
    merge_command = {"/bin/bash", "-c", "printf merged > \"$1\"", "merge", (tmp / "merged").string()};
  }
};

SlurmOptions FullOptions() {
  SlurmOptions o;
  o.partition = "short";
  o.time = "01:30:00";
  o.cpus_per_task = 4;
  o.mem = "6G";
  o.account = "lab 42";
  o.sbatch_args = {"--qos=high", "--constraint=avx2&ssd", "--exclusive"};
  return o;
}

TEST(SlurmScripts, DirectivesCarryEveryOptionAndTheArrayCoversThePlan) {
  Case s;
  const auto scripts = WriteSlurmScripts(s.out_dir, s.names, s.fold_command, s.merge_command, FullOptions());
  const fs::path dir = fs::absolute(s.out_dir);
  EXPECT_EQ(scripts.folds, dir / "slurm" / "folds.sbatch");
  EXPECT_EQ(scripts.merge, dir / "slurm" / "merge.sbatch");
  EXPECT_EQ(scripts.fold_count, 3);
  EXPECT_TRUE(fs::is_directory(scripts.logs));
  const std::string folds = ReadText(scripts.folds);
  const std::string merge = ReadText(scripts.merge);
  EXPECT_EQ(folds.rfind("#!/bin/bash\n", 0), 0u);
  for (const std::string line :
       {"#SBATCH --array=0-2\n", "#SBATCH --cpus-per-task=4\n", "#SBATCH --partition=short\n",
        "#SBATCH --time=01:30:00\n", "#SBATCH --mem=6G\n", "#SBATCH --account=\"lab 42\"\n",
        "#SBATCH --qos=high\n", "#SBATCH --constraint=avx2&ssd\n", "#SBATCH --exclusive\n",
        "#SBATCH --open-mode=append\n", "#SBATCH --job-name=\"handpose-run dir %x\"\n"})
    EXPECT_NE(folds.find(line), std::string::npos) << line << "in\n" << folds;
  // The job runs where it was submitted from; a '%' in a log path is doubled for sbatch.
  EXPECT_NE(folds.find("#SBATCH --chdir=" + fs::current_path().string() + "\n"), std::string::npos);
  EXPECT_NE(folds.find("#SBATCH --output=\"" + dir.parent_path().string() +
                       "/run dir %%x/slurm/logs/fold-%2a.out\"\n"),
            std::string::npos)
      << "expected the literal % of the folder doubled, sbatch's %2a kept:\n"
      << folds;
  EXPECT_NE(folds.find("exec " + ShellJoin(s.fold_command) + "\n"), std::string::npos);

  for (const std::string line : {"#SBATCH --cpus-per-task=1\n", "#SBATCH --partition=short\n",
                                 "#SBATCH --kill-on-invalid-dep=yes\n", "#SBATCH --account=\"lab 42\"\n",
                                 "#SBATCH --job-name=\"handpose-run dir %x-merge\"\n"})
    EXPECT_NE(merge.find(line), std::string::npos) << line << "in\n" << merge;
  EXPECT_EQ(merge.find("--array"), std::string::npos);
  EXPECT_NE(merge.find("/run dir %%x/slurm/logs/merge.out\"\n"), std::string::npos) << merge;
  EXPECT_NE(merge.find("exec " + ShellJoin(s.merge_command) + "\n"), std::string::npos);
  for (const auto& path : {scripts.folds, scripts.merge}) {
    const auto syntax = RunProcess({"/bin/bash", "-n", path.string()});
    EXPECT_EQ(syntax.exit_code, 0) << path << ": " << syntax.err;
  }
  // Nothing but the two scripts and the log folder; no temporaries left.
  int entries = 0;
  for ([[maybe_unused]] const auto& e : fs::directory_iterator(dir / "slurm")) ++entries;
  EXPECT_EQ(entries, 3);
}

TEST(SlurmScripts, TheArrayTaskRunsTheFoldCommandWithEveryArgumentIntact) {
  Case s;
  const auto scripts = WriteSlurmScripts(s.out_dir, s.names, s.fold_command, s.merge_command, {});
  // What slurmd does, minus the scheduling: bash runs the script with the task's index.
  const auto r = RunProcess({"/usr/bin/env", "SLURM_ARRAY_TASK_ID=2", "SLURM_ARRAY_JOB_ID=77",
                             "/bin/bash", scripts.folds.string()});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(SplitNul(ReadText(s.capture)), s.fold_args);
  EXPECT_NE(r.out.find("handpose: fold 2 (fold-02-it's) as job 77_2 on "), std::string::npos) << r.out;

  const auto m = RunProcess({"/usr/bin/env", "SLURM_JOB_ID=78", "/bin/bash", scripts.merge.string()});
  ASSERT_EQ(m.exit_code, 0) << m.err;
  EXPECT_EQ(ReadText(s.tmp / "merged"), "merged");
}

TEST(SlurmScripts, AnIndexOutsideThePlanOrNoArrayTaskStopsBeforeTheFoldCommand) {
  Case s;
  const auto scripts = WriteSlurmScripts(s.out_dir, s.names, s.fold_command, s.merge_command, {});
  const auto out_of_range =
      RunProcess({"/usr/bin/env", "SLURM_ARRAY_TASK_ID=3", "/bin/bash", scripts.folds.string()});
  EXPECT_EQ(out_of_range.exit_code, 2);
  EXPECT_NE(out_of_range.err.find("array index 3 outside the plan's 3 folds (0..2)"), std::string::npos)
      << out_of_range.err;
  const auto no_task = RunProcess({"/usr/bin/env", "-u", "SLURM_ARRAY_TASK_ID", "/bin/bash", scripts.folds.string()});
  EXPECT_NE(no_task.exit_code, 0);
  EXPECT_NE(no_task.err.find("run this script as a Slurm array: sbatch --array=0-2"), std::string::npos)
      << no_task.err;
  EXPECT_FALSE(fs::exists(s.capture));
}

TEST(SlurmScripts, RejectsWhatCannotWorkAndWritesNothing) {
  Case s;
  const auto expect_usage = [&](const SlurmOptions& o, const std::vector<std::string>& names,
                                const std::vector<std::string>& fold_command, const fs::path& dir,
                                const std::string& needle) {
    try {
      WriteSlurmScripts(dir, names, fold_command, s.merge_command, o);
      ADD_FAILURE() << "no error; expected one naming '" << needle << "'";
    } catch (const UsageError& e) {
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    }
    EXPECT_FALSE(fs::exists(dir / "slurm")) << "half-written output for '" << needle << "'";
  };
  const SlurmOptions plain;
  expect_usage(plain, {}, s.fold_command, s.out_dir, "no folds");
  expect_usage(plain, s.names, {"/bin/true", "--fold", "3"}, s.out_dir, "--fold env");
  expect_usage(plain, s.names, {"/bin/true", "--fold", "env", "--submit", "slurm"}, s.out_dir, "must not submit again");
  expect_usage(plain, s.names, {"/bin/true", "--fold=env", "--submit=slurm"}, s.out_dir, "must not submit again");
  SlurmOptions o = plain;
  o.partition = "a\nb";
  expect_usage(o, s.names, s.fold_command, s.out_dir, "--partition");
  o = plain;
  o.cpus_per_task = 0;
  expect_usage(o, s.names, s.fold_command, s.out_dir, "--cpus-per-task");
  for (const std::string bad : {"--array=1-2", "-a 1", "--dependency=afterok:1", "--output=x", "-o x",
                                "--chdir=/", "--parsable"}) {
    o = plain;
    o.sbatch_args = {bad};
    expect_usage(o, s.names, s.fold_command, s.out_dir, "set by handpose");
  }
  o = plain;
  o.sbatch_args = {"qos=high"};
  expect_usage(o, s.names, s.fold_command, s.out_dir, "starting with '-'");
  expect_usage(plain, s.names, s.fold_command, s.tmp / "say \"hi\"", "#SBATCH");
}

TEST(SlurmSubmit, DryRunWritesTheScriptsAndReturnsCommandsWithoutSbatch) {
  Case s;
  const ScopedEnv no_sbatch("PATH", s.tmp.path().string());  // a PATH without sbatch
  SlurmOptions o;
  o.dry_run = true;
  const auto sub = SubmitToSlurm(s.out_dir, s.names, s.fold_command, s.merge_command, o);
  EXPECT_TRUE(fs::exists(sub.scripts.folds));
  EXPECT_TRUE(fs::exists(sub.scripts.merge));
  EXPECT_TRUE(sub.folds_job_id.empty());
  EXPECT_TRUE(sub.merge_job_id.empty());
  EXPECT_EQ(sub.folds_command,
            (std::vector<std::string>{"sbatch", "--parsable", sub.scripts.folds.string()}));
  EXPECT_EQ(sub.merge_command, (std::vector<std::string>{"sbatch", "--parsable", "--dependency=afterok:$folds_job",
                                                         sub.scripts.merge.string()}));
  EXPECT_EQ(sub.shell_commands,
            "folds_job=$(sbatch --parsable " + ShellQuote(sub.scripts.folds.string()) +
                ")\nsbatch --parsable --dependency=afterok:\"${folds_job%%;*}\" " +
                ShellQuote(sub.scripts.merge.string()) + "\n");
  const auto syntax = RunProcess({"/bin/bash", "-n", "-c", sub.shell_commands});
  EXPECT_EQ(syntax.exit_code, 0) << syntax.err;

  const auto resubmit = SubmitSlurmScripts(sub.scripts, o, "1,2");
  EXPECT_EQ(resubmit.folds_command, (std::vector<std::string>{"sbatch", "--parsable", "--array=1,2",
                                                              sub.scripts.folds.string()}));
  EXPECT_EQ(SubmitSlurmScripts(sub.scripts, o, "0-2%1").folds_command[2], "--array=0-2%1");
  for (const std::string bad : {"1;rm", "3", "0-3", "1,,2", "-1", "%2", "1-", "a"})
    EXPECT_THROW(SubmitSlurmScripts(sub.scripts, o, bad), UsageError) << bad;
}

TEST(SlurmSubmit, APlanIsSubmittedWithItsFoldNamesAndCommands) {
  Case s;
  Plan plan;
  plan.experiment = "grasp";
  plan.report_dir = s.out_dir;
  for (int i = 0; i < 3; ++i) plan.folds.push_back({i, s.names[static_cast<size_t>(i)], s.out_dir / "folds" / s.names[static_cast<size_t>(i)]});
  plan.fold_command = s.fold_command;
  plan.merge_command = s.merge_command;
  SlurmOptions o;
  o.dry_run = true;
  const auto sub = SubmitPlanToSlurm(plan, o);
  EXPECT_EQ(sub.scripts.fold_count, 3);
  const std::string folds = ReadText(sub.scripts.folds);
  EXPECT_NE(folds.find("folds=( 'fold-00-env a' 'fold-01-env b' 'fold-02-it'\\''s' )"), std::string::npos) << folds;
  EXPECT_NE(folds.find("exec " + ShellJoin(s.fold_command)), std::string::npos);
  EXPECT_NE(ReadText(sub.scripts.merge).find("exec " + ShellJoin(s.merge_command)), std::string::npos);

  plan.fold_command.clear();  // as a co-clustered task run's plan
  try {
    SubmitPlanToSlurm(plan, o);
    FAIL() << "submitted a plan without a fold command";
  } catch (const UsageError& e) {
    EXPECT_NE(std::string(e.what()).find("--jobs N"), std::string::npos) << e.what();
  }
}

TEST(SlurmSubmit, MissingSbatchIsAUsageErrorSayingWhatToInstall) {
  Case s;
  const ScopedEnv no_sbatch("PATH", s.tmp.path().string());
  try {
    SubmitToSlurm(s.out_dir, s.names, s.fold_command, s.merge_command, {});
    FAIL() << "submitted without sbatch";
  } catch (const UsageError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("'sbatch' not found in PATH"), std::string::npos) << what;
    EXPECT_NE(what.find("slurm-client"), std::string::npos) << what;
    EXPECT_NE(what.find("scripts/slurm-local start"), std::string::npos) << what;
  }
}

TEST(SlurmSubmit, AFailingSbatchIsAnIoErrorCarryingItsMessage) {
  Case s;
  if (::access("/usr/bin/sbatch", X_OK) != 0)
    GTEST_SKIP() << "Debian's sbatch not installed (scripts/install-deps installs slurm-wlm)";
  // The real sbatch, given a configuration it cannot parse (a missing file would
  // make it retry for a minute).
  handpose::testing::WriteText(s.tmp / "broken.conf", "no-such-key here\n");
  const ScopedEnv conf("SLURM_CONF", (s.tmp / "broken.conf").string());
  SlurmOptions o;
  o.sbatch = "/usr/bin/sbatch";
  try {
    SubmitToSlurm(s.out_dir, s.names, s.fold_command, s.merge_command, o);
    FAIL() << "sbatch succeeded without a configuration";
  } catch (const IoError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("/usr/bin/sbatch --parsable"), std::string::npos) << what;
    EXPECT_NE(what.find("folds.sbatch"), std::string::npos) << what;
    EXPECT_NE(what.find("sbatch: error"), std::string::npos) << "sbatch's own stderr missing: " << what;
    EXPECT_NE(what.find("broken.conf"), std::string::npos) << what;
  }
}

TEST(SlurmEnvironment, CpusPerTaskIsTheThreadDefaultAndIsValidated) {
  {
    const ScopedEnv unset("SLURM_CPUS_PER_TASK", std::nullopt);
    EXPECT_EQ(SlurmCpusPerTask(), std::nullopt);
  }
  {
    const ScopedEnv four("SLURM_CPUS_PER_TASK", "4");
    EXPECT_EQ(SlurmCpusPerTask(), 4);
  }
  for (const std::string bad : {"0", "-2", "abc", "4x", "", " 4", "99999"}) {
    const ScopedEnv v("SLURM_CPUS_PER_TASK", bad);
    EXPECT_THROW(SlurmCpusPerTask(), ConfigError) << "'" << bad << "'";
  }
}

TEST(SlurmEnvironment, ArrayTaskIdIsTheFoldIndexWithinThePlan) {
  {
    const ScopedEnv unset("SLURM_ARRAY_TASK_ID", std::nullopt);
    try {
      SlurmArrayFoldIndex(4);
      FAIL();
    } catch (const UsageError& e) {
      EXPECT_NE(std::string(e.what()).find("$SLURM_ARRAY_TASK_ID is not set"), std::string::npos) << e.what();
    }
  }
  {
    const ScopedEnv v("SLURM_ARRAY_TASK_ID", "3");
    EXPECT_EQ(SlurmArrayFoldIndex(4), 3);
    try {
      SlurmArrayFoldIndex(3);
      FAIL();
    } catch (const UsageError& e) {
      EXPECT_NE(std::string(e.what()).find("the plan has 3 folds (indices 0..2)"), std::string::npos)
          << e.what();
    }
  }
  for (const std::string bad : {"-1", "x", "", "1.5"}) {
    const ScopedEnv v("SLURM_ARRAY_TASK_ID", bad);
    EXPECT_THROW(SlurmArrayFoldIndex(4), UsageError) << "'" << bad << "'";
  }
}

}  // namespace HANDPOSE_TEST_FILE_ID
}  // namespace
}  // namespace handpose::experiment
