#include "handpose/experiment/slurm.hpp"

#include <poll.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cctype>
#include <cerrno>
#include <charconv>
#include <climits>
#include <cstdlib>
#include <cstring>

#include <fmt/format.h>

#include "handpose/core/atomic_file.hpp"
#include "handpose/core/error.hpp"
#include "handpose/experiment/plan.hpp"

extern char** environ;

namespace handpose::experiment {
namespace fs = std::filesystem;

namespace {

// Options sbatch must not get twice: the scripts set them, and a second value would
// silently move logs or break the array/merge wiring.
constexpr std::array<std::string_view, 12> kReservedSbatchOptions = {
    "--array", "-a", "--dependency", "-d", "--output", "-o",
    "--error", "-e", "--chdir",      "-D", "--open-mode", "--parsable"};

// sbatch reads #SBATCH lines with its own parser, not bash: it splits on blanks, and a
// value in double quotes may hold blanks (checked on Slurm 22.05 by the cluster test).
// Newlines, quotes and backslashes inside a value are refused rather than guessed at.
std::string SbatchValue(const std::string& what, const std::string& value) {
  if (value.find_first_of("\n\r\"\\") != std::string::npos)
    throw UsageError(fmt::format(
        "{}: '{}' cannot be written into an #SBATCH line (newline, '\"' or '\\'); use a "
        "value without them",
        what, value));
  if (value.find_first_of(" \t") != std::string::npos) return "\"" + value + "\"";
  return value;
}

// sbatch expands %A, %a, %j ... in --output; a literal '%' in the folder is "%%".
std::string OutputPattern(const fs::path& folder, const std::string& leaf_pattern) {
  std::string out;
  for (const char c : folder.string()) {
    out += c;
    if (c == '%') out += '%';
  }
  return out + "/" + leaf_pattern;
}

bool HasFoldEnv(const std::vector<std::string>& argv) {
  for (size_t i = 0; i < argv.size(); ++i) {
    if (argv[i] == "--fold=env") return true;
    if (argv[i] == "--fold" && i + 1 < argv.size() && argv[i + 1] == "env") return true;
  }
  return false;
}

void CheckExtraArg(const std::string& arg) {
  if (arg.empty() || arg[0] != '-')
    throw UsageError(fmt::format(
        "--sbatch-arg '{}': expected an sbatch option starting with '-', e.g. --qos=high", arg));
  const std::string name = arg.substr(0, arg.find_first_of("= "));
  for (const auto reserved : kReservedSbatchOptions) {
    if (name == reserved || (reserved.size() == 2 && arg.rfind(reserved, 0) == 0))
      throw UsageError(fmt::format(
          "--sbatch-arg '{}': {} is set by handpose's scripts (array over the planned folds, "
          "afterok merge, logs under DIR/slurm/logs); leave it out",
          arg, reserved));
  }
}

std::string Directive(const std::string& option, const std::string& value) {
  return "#SBATCH " + option + "=" + SbatchValue(option, value) + "\n";
}

std::string CommonDirectives(const SlurmOptions& options) {
  std::string s;
  if (!options.partition.empty()) s += Directive("--partition", options.partition);
  if (!options.time.empty()) s += Directive("--time", options.time);
  if (!options.mem.empty()) s += Directive("--mem", options.mem);
  if (!options.account.empty()) s += Directive("--account", options.account);
  for (const auto& arg : options.sbatch_args) {
    CheckExtraArg(arg);
    s += "#SBATCH " + SbatchValue("--sbatch-arg", arg) + "\n";
  }
  return s;
}

std::string FoldsScript(const fs::path& dir, const fs::path& logs, const fs::path& work_dir,
                        const std::vector<std::string>& fold_names,
                        const std::vector<std::string>& fold_command,
                        const SlurmOptions& options, const std::string& job_name) {
  const int n = static_cast<int>(fold_names.size());
  std::string s = "#!/bin/bash\n";
  s += fmt::format(
      "# Written by handpose: one Slurm array task per fold of {}, each running\n"
      "# the fold command with `--fold env` (the index is $SLURM_ARRAY_TASK_ID).\n"
      "# Rerun folds that failed or were cancelled:  sbatch --array=2,5 {}\n"
      "# then the merge:  sbatch --dependency=afterok:<that job id> {}\n",
      (dir / "folds.json").string(), (dir / "slurm" / "folds.sbatch").string(),
      (dir / "slurm" / "merge.sbatch").string());
  s += Directive("--job-name", job_name);
  s += fmt::format("#SBATCH --array=0-{}\n", n - 1);
  s += fmt::format("#SBATCH --cpus-per-task={}\n", options.cpus_per_task);
  s += CommonDirectives(options);
  s += Directive("--chdir", work_dir.string());
  // %2a: fold-00.out, matching the fold folders' numbering; append keeps the log of an
  // attempt that failed when the index is resubmitted.
  s += Directive("--output", OutputPattern(logs, "fold-%2a.out"));
  s += "#SBATCH --open-mode=append\n";
  s += "set -euo pipefail\n";
  s += "folds=(";
  for (const auto& name : fold_names) s += " " + ShellQuote(name);
  s += " )\n";
  s += fmt::format(
      "index=\"${{SLURM_ARRAY_TASK_ID:?run this script as a Slurm array: sbatch --array=0-{} "
      "folds.sbatch}}\"\n",
      n - 1);
  s += fmt::format(
      "if (( index < 0 || index >= {0} )); then\n"
      "  echo \"handpose: array index $index outside the plan's {0} folds (0..{1})\" >&2\n"
      "  exit 2\n"
      "fi\n",
      n, n - 1);
  s += "echo \"handpose: fold $index (${folds[$index]}) as job "
       "${SLURM_ARRAY_JOB_ID}_${index} on $(hostname) at $(date -u +%Y-%m-%dT%H:%M:%SZ)\"\n";
  s += "exec " + ShellJoin(fold_command) + "\n";
  return s;
}

std::string MergeScript(const fs::path& dir, const fs::path& logs, const fs::path& work_dir,
                        const std::vector<std::string>& merge_command,
                        const SlurmOptions& options, const std::string& job_name) {
  std::string s = "#!/bin/bash\n";
  s += fmt::format(
      "# Written by handpose: merges the folds of {} once every array task of\n"
      "# folds.sbatch has succeeded (submitted with --dependency=afterok:<array job>).\n",
      (dir / "folds.json").string());
  s += Directive("--job-name", job_name + "-merge");
  s += "#SBATCH --cpus-per-task=1\n";
  s += CommonDirectives(options);
  s += Directive("--chdir", work_dir.string());
  s += Directive("--output", OutputPattern(logs, "merge.out"));
  s += "#SBATCH --open-mode=append\n";
  // A failed or cancelled fold can never satisfy afterok; without this the merge job
  // would wait in the queue forever (reason DependencyNeverSatisfied).
  s += "#SBATCH --kill-on-invalid-dep=yes\n";
  s += "set -euo pipefail\n";
  s += "echo \"handpose: merge as job ${SLURM_JOB_ID} on $(hostname) at "
       "$(date -u +%Y-%m-%dT%H:%M:%SZ)\"\n";
  s += "exec " + ShellJoin(merge_command) + "\n";
  return s;
}

// The program's path, searched in $PATH like execvp would, or "" when absent.
fs::path FindProgram(const std::string& program) {
  if (program.find('/') != std::string::npos)
    return ::access(program.c_str(), X_OK) == 0 ? fs::path(program) : fs::path();
  const char* path_env = std::getenv("PATH");
  std::string_view path = path_env ? path_env : "";
  while (true) {
    const size_t colon = path.find(':');
    const std::string entry(path.substr(0, colon));
    const fs::path candidate = fs::path(entry.empty() ? "." : entry) / program;
    if (::access(candidate.c_str(), X_OK) == 0 && !fs::is_directory(candidate)) return candidate;
    if (colon == std::string_view::npos) break;
    path.remove_prefix(colon + 1);
  }
  return {};
}

struct Captured {
  int exit_code = -1;
  std::string out, err;
};

Captured Run(const fs::path& program, const std::vector<std::string>& argv) {
  int out_pipe[2], err_pipe[2];
  if (::pipe(out_pipe) != 0) throw IoError(fmt::format("pipe: {}", std::strerror(errno)));
  if (::pipe(err_pipe) != 0) {
    ::close(out_pipe[0]);
    ::close(out_pipe[1]);
    throw IoError(fmt::format("pipe: {}", std::strerror(errno)));
  }
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_adddup2(&actions, out_pipe[1], 1);
  posix_spawn_file_actions_adddup2(&actions, err_pipe[1], 2);
  for (const int fd : {out_pipe[0], out_pipe[1], err_pipe[0], err_pipe[1]})
    posix_spawn_file_actions_addclose(&actions, fd);
  std::vector<char*> args;
  for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);
  pid_t pid = 0;
  const int rc = ::posix_spawn(&pid, program.c_str(), &actions, nullptr, args.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  ::close(out_pipe[1]);
  ::close(err_pipe[1]);
  Captured c;
  if (rc != 0) {
    ::close(out_pipe[0]);
    ::close(err_pipe[0]);
    throw IoError(fmt::format("cannot start {}: {}", program.string(), std::strerror(rc)));
  }
  // Both pipes at once, so a child that fills one while we block on the other cannot
  // dead-lock.
  std::array<pollfd, 2> fds{{{out_pipe[0], POLLIN, 0}, {err_pipe[0], POLLIN, 0}}};
  std::array<std::string*, 2> sinks{&c.out, &c.err};
  int open_fds = 2;
  while (open_fds > 0) {
    if (::poll(fds.data(), fds.size(), -1) < 0) {
      if (errno == EINTR) continue;
      break;
    }
    for (size_t i = 0; i < fds.size(); ++i) {
      if (fds[i].fd < 0 || !(fds[i].revents & (POLLIN | POLLHUP | POLLERR))) continue;
      char buf[4096];
      const ssize_t got = ::read(fds[i].fd, buf, sizeof buf);
      if (got > 0) {
        sinks[i]->append(buf, static_cast<size_t>(got));
      } else if (got == 0 || errno != EINTR) {
        ::close(fds[i].fd);
        fds[i].fd = -1;
        --open_fds;
      }
    }
  }
  for (const auto& f : fds)
    if (f.fd >= 0) ::close(f.fd);
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  c.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  return c;
}

std::string Trim(std::string s) {
  while (!s.empty() && std::isspace(static_cast<unsigned char>(s.back()))) s.pop_back();
  size_t b = 0;
  while (b < s.size() && std::isspace(static_cast<unsigned char>(s[b]))) ++b;
  return s.substr(b);
}

// `sbatch --parsable` prints "JOBID" or "JOBID;CLUSTER".
std::string SubmitOne(const fs::path& sbatch, const std::vector<std::string>& argv,
                      const fs::path& script) {
  const Captured c = Run(sbatch, argv);
  const std::string err = Trim(c.err);
  if (c.exit_code != 0)
    throw IoError(fmt::format("{} failed (exit {}) submitting {}: {}", ShellJoin(argv),
                              c.exit_code, script.string(), err.empty() ? "(no message)" : err));
  const std::string out = Trim(c.out);
  const std::string id = out.substr(0, out.find(';'));
  if (id.empty() || !std::all_of(id.begin(), id.end(), [](char ch) { return ch >= '0' && ch <= '9'; }))
    throw IoError(fmt::format("{} submitting {}: expected a job id on stdout, got '{}'",
                              ShellJoin(argv), script.string(), out));
  return id;
}

// "2", "1,4-5", "0-7%2" (at most 2 at a time): every index must be a planned fold, or the
// task would start only to stop at the script's range check.
void CheckArrayIndices(const std::string& indices, int fold_count) {
  if (indices.empty()) return;
  const auto bad = [&](const std::string& why) {
    return UsageError(fmt::format("array indices '{}': {}; expected e.g. 2, 1,4-5 or 0-{}%2", indices, why,
                                  fold_count - 1));
  };
  const std::string list = indices.substr(0, indices.find('%'));
  if (list.empty() || list.find_first_not_of("0123456789,-") != std::string::npos) throw bad("not a list of indices");
  size_t start = 0;
  while (start <= list.size()) {
    const size_t comma = std::min(list.find(',', start), list.size());
    const std::string item = list.substr(start, comma - start);
    const size_t dash = item.find('-');
    for (const std::string& number : {item.substr(0, dash), dash == std::string::npos ? item : item.substr(dash + 1)}) {
      if (number.empty() || number.size() > 9) throw bad("'" + item + "' is not an index or a range");
      if (std::stoi(number) >= fold_count)
        throw bad(fmt::format("{} is beyond the plan's {} folds", number, fold_count));
    }
    start = comma + 1;
  }
}

std::optional<long> ParseEnvInt(const char* name) {
  const char* v = std::getenv(name);
  if (!v) return std::nullopt;
  const std::string_view s(v);
  long value = 0;
  const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), value);
  if (s.empty() || ec != std::errc() || end != s.data() + s.size()) return LONG_MIN;
  return value;
}

}  // namespace

std::string ShellQuote(std::string_view word) {
  const bool safe = !word.empty() && std::all_of(word.begin(), word.end(), [](char c) {
    return std::isalnum(static_cast<unsigned char>(c)) || std::strchr("@%+=:,./-_", c);
  });
  if (safe) return std::string(word);
  std::string out = "'";
  for (const char c : word) {
    if (c == '\'')
      out += "'\\''";
    else
      out += c;
  }
  return out + "'";
}

std::string ShellJoin(const std::vector<std::string>& argv) {
  std::string out;
  for (size_t i = 0; i < argv.size(); ++i) {
    if (i > 0) out += ' ';
    // An unquoted NAME=VALUE first word would be a variable assignment, not a program.
    const std::string word = ShellQuote(argv[i]);
    const bool bare_assignment = i == 0 && word == argv[i] && word.find('=') != std::string::npos;
    out += bare_assignment ? "'" + word + "'" : word;
  }
  return out;
}

SlurmScripts WriteSlurmScripts(const fs::path& out_dir, const std::vector<std::string>& fold_names,
                               const std::vector<std::string>& fold_command,
                               const std::vector<std::string>& merge_command,
                               const SlurmOptions& options) {
  if (fold_names.empty()) throw UsageError("--submit slurm: the plan has no folds; nothing to submit");
  if (fold_command.empty() || merge_command.empty())
    throw UsageError("--submit slurm: empty fold or merge command");
  // A task that itself submits would queue the whole array again from every task.
  for (const auto* command : {&fold_command, &merge_command})
    for (const auto& arg : *command)
      if (arg == "--submit" || arg.rfind("--submit=", 0) == 0)
        throw UsageError(fmt::format(
            "--submit slurm: the fold and merge commands must not submit again (drop --submit from "
            "them), got: {}",
            ShellJoin(*command)));
  if (!HasFoldEnv(fold_command))
    throw UsageError(fmt::format(
        "--submit slurm: the fold command must read its index from the array task "
        "(`--fold env`), got: {}",
        ShellJoin(fold_command)));
  if (options.cpus_per_task < 1)
    throw UsageError(fmt::format("--cpus-per-task: expected at least 1, got {}", options.cpus_per_task));
  const fs::path dir = fs::absolute(out_dir).lexically_normal();
  const fs::path work_dir = fs::current_path();
  std::string job_name = options.job_name;
  if (job_name.empty()) {
    const std::string leaf = (dir.filename().empty() ? dir.parent_path() : dir).filename().string();
    job_name = "handpose-" + leaf;
  }
  SlurmScripts scripts;
  scripts.folds = dir / "slurm" / "folds.sbatch";
  scripts.merge = dir / "slurm" / "merge.sbatch";
  scripts.logs = dir / "slurm" / "logs";
  scripts.fold_count = static_cast<int>(fold_names.size());
  // Both texts first, so a bad option leaves no half-written pair behind.
  const std::string folds =
      FoldsScript(dir, scripts.logs, work_dir, fold_names, fold_command, options, job_name);
  const std::string merge = MergeScript(dir, scripts.logs, work_dir, merge_command, options, job_name);
  std::error_code ec;
  fs::create_directories(scripts.logs, ec);
  if (ec) throw IoError(fmt::format("{}: cannot create folder: {}", scripts.logs.string(), ec.message()));
  WriteFileAtomic(scripts.folds, folds);
  WriteFileAtomic(scripts.merge, merge);
  return scripts;
}

SlurmSubmission SubmitSlurmScripts(const SlurmScripts& scripts, const SlurmOptions& options,
                                   const std::string& array_indices) {
  CheckArrayIndices(array_indices, scripts.fold_count);
  SlurmSubmission sub;
  sub.scripts = scripts;
  sub.folds_command = {options.sbatch, "--parsable"};
  if (!array_indices.empty()) sub.folds_command.push_back("--array=" + array_indices);
  sub.folds_command.push_back(scripts.folds.string());
  const auto merge_command = [&](const std::string& folds_id) {
    return std::vector<std::string>{options.sbatch, "--parsable", "--dependency=afterok:" + folds_id,
                                    scripts.merge.string()};
  };
  // ${folds_job%%;*}: --parsable appends ";CLUSTER" on multi-cluster sites.
  sub.shell_commands = "folds_job=$(" + ShellJoin(sub.folds_command) + ")\n" +
                       ShellQuote(options.sbatch) +
                       " --parsable --dependency=afterok:\"${folds_job%%;*}\" " +
                       ShellQuote(scripts.merge.string()) + "\n";
  if (options.dry_run) {
    sub.merge_command = merge_command("$folds_job");
    return sub;
  }
  const fs::path sbatch = FindProgram(options.sbatch);
  if (sbatch.empty())
    throw UsageError(fmt::format(
        "--submit slurm: '{}' not found in PATH. Submit from a Slurm login node, install "
        "Debian's slurm-client (apt-get install slurm-client), or start a one-node test "
        "cluster with scripts/slurm-local start; --dry-run writes {} without submitting",
        options.sbatch, scripts.folds.string()));
  sub.folds_job_id = SubmitOne(sbatch, sub.folds_command, scripts.folds);
  sub.merge_command = merge_command(sub.folds_job_id);
  try {
    sub.merge_job_id = SubmitOne(sbatch, sub.merge_command, scripts.merge);
  } catch (const IoError& e) {
    throw IoError(fmt::format(
        "{}; the fold array is already queued as job {}: submit the merge with `{}` or "
        "cancel the folds with `scancel {}`",
        e.what(), sub.folds_job_id, ShellJoin(sub.merge_command), sub.folds_job_id));
  }
  return sub;
}

SlurmSubmission SubmitToSlurm(const fs::path& out_dir, const std::vector<std::string>& fold_names,
                              const std::vector<std::string>& fold_command,
                              const std::vector<std::string>& merge_command,
                              const SlurmOptions& options) {
  return SubmitSlurmScripts(WriteSlurmScripts(out_dir, fold_names, fold_command, merge_command, options),
                            options);
}

SlurmSubmission SubmitPlanToSlurm(const Plan& plan, const SlurmOptions& options) {
  if (plan.fold_command.empty())
    throw UsageError(fmt::format(
        "--submit slurm: the {} run in {} has no per-fold command (a co-clustered task run plans its "
        "second pass from the first pass's results); run it as one job with several cores and --jobs N",
        plan.experiment, plan.report_dir.string()));
  std::vector<std::string> names;
  for (const auto& fold : plan.folds) names.push_back(fold.name);
  return SubmitToSlurm(plan.report_dir, names, plan.fold_command, plan.merge_command, options);
}

std::optional<int> SlurmCpusPerTask() {
  const auto v = ParseEnvInt("SLURM_CPUS_PER_TASK");
  if (!v) return std::nullopt;
  if (*v < 1 || *v > 4096)
    throw ConfigError(fmt::format("$SLURM_CPUS_PER_TASK: expected an integer in 1..4096, got '{}'",
                                  std::getenv("SLURM_CPUS_PER_TASK")));
  return static_cast<int>(*v);
}

int SlurmArrayFoldIndex(int fold_count) {
  const auto v = ParseEnvInt("SLURM_ARRAY_TASK_ID");
  if (!v)
    throw UsageError(
        "--fold env: $SLURM_ARRAY_TASK_ID is not set; run it as a Slurm array task "
        "(DIR/slurm/folds.sbatch) or give the fold index, --fold N");
  if (*v < 0 || *v >= fold_count)
    throw UsageError(fmt::format(
        "--fold env: $SLURM_ARRAY_TASK_ID is '{}', but the plan has {} folds (indices 0..{}); "
        "submit the array as --array=0-{} or a subset of it",
        std::getenv("SLURM_ARRAY_TASK_ID"), fold_count, fold_count - 1, fold_count - 1));
  return static_cast<int>(*v);
}

}  // namespace handpose::experiment
