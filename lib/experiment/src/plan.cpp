#include "handpose/experiment/plan.hpp"

#include <fcntl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <thread>

#include <fmt/format.h>
#include <toml++/toml.h>

#include "handpose/core/atomic_file.hpp"
#include "handpose/core/error.hpp"
#include "handpose/core/logging.hpp"
#include "handpose/core/progress.hpp"
#include "handpose/eval/fold_output.hpp"

namespace handpose::experiment {

namespace fs = std::filesystem;
using nlohmann::json;

json Plan::ToJson() const {
  json j = {{"experiment", experiment}, {"report", report_dir.string()}, {"folds", json::array()},
            {"fold_command", fold_command}, {"merge_command", merge_command}};
  for (const auto& f : folds) j["folds"].push_back({{"index", f.index}, {"name", f.name}, {"dir", f.dir.string()}});
  return j;
}

json RunRecord::ToJson() const {
  return {{"format", kRunRecordFormat}, {"format_version", kRunRecordVersion}, {"experiment", experiment},
          {"config_toml", config_toml}, {"provenance", provenance}, {"report", report}};
}

RunRecord RunRecord::FromJson(const json& j, const std::string& source) {
  if (!j.is_object() || j.value("format", "") != kRunRecordFormat)
    throw InputError::At(source, "format", std::string("\"") + kRunRecordFormat + "\"", j.is_object() && j.contains("format") ? j["format"].dump() : "none");
  if (j.value("format_version", 0) != kRunRecordVersion)
    throw InputError::At(source, "format_version", std::to_string(kRunRecordVersion), j.contains("format_version") ? j["format_version"].dump() : "none");
  RunRecord r;
  try {
    r.experiment = j.at("experiment").get<std::string>();
    r.config_toml = j.at("config_toml").get<std::string>();
    r.provenance = j.at("provenance");
    r.report = j.at("report");
  } catch (const json::exception& e) {
    throw InputError::At(source, "", "experiment, config_toml, provenance, report", e.what());
  }
  return r;
}

std::string SafeName(const std::string& s) {
  std::string o;
  for (char c : s) o += (std::isalnum(static_cast<unsigned char>(c)) || c == '-' || c == '_') ? c : '_';
  return o;
}

fs::path FoldDir(const fs::path& report_dir, int index, const std::string& name) {
  return report_dir / "folds" / fmt::format("fold-{:02d}-{}", index, SafeName(name));
}

namespace {

// The parts of a record that must agree between the processes of one run; created_utc and
// the command line (which names the fold) differ by design.
json Comparable(const RunRecord& r) {
  json p = r.provenance;
  p.erase("created_utc");
  p.erase("command_line");
  return {{"experiment", r.experiment}, {"config_toml", r.config_toml}, {"provenance", p}, {"report", r.report}};
}

}  // namespace

void WriteOrCheckRunRecord(const fs::path& report_dir, const RunRecord& record, OtherRun other) {
  const fs::path file = report_dir / "run.json";
  if (fs::exists(file)) {
    const RunRecord old = ReadRunRecord(report_dir);
    const json a = Comparable(old), b = Comparable(record);
    std::string differs;
    for (const auto& [key, value] : a.items())
      if (b.at(key) != value) differs += (differs.empty() ? "" : ", ") + key;
    if (differs.empty()) return;
    if (other == OtherRun::kRefuse)
      throw ConfigError(fmt::format("{}: this run's {} differs from the one recorded by the run that planned {} "
                                    "(its folds would not fit together); use another --report or delete the folder",
                                    file.string(), differs, report_dir.string()));
    LogWarn("{} holds another run (its {} differ); removing its folds and starting afresh", report_dir.string(), differs);
    fs::remove_all(report_dir / "folds");
    fs::remove(report_dir / "folds.json");
    fs::remove(file);
  }
  WriteFileAtomic(file, record.ToJson().dump(2) + "\n");
}

RunRecord ReadRunRecord(const fs::path& report_dir) {
  const fs::path file = report_dir / "run.json";
  if (!fs::exists(file))
    throw InputError::At(file.string(), "", "the run record written when the run was planned", "no such file");
  json j;
  try {
    j = json::parse(ReadFile(file));
  } catch (const json::parse_error& e) {
    throw InputError::At(file.string(), "", "JSON", e.what());
  }
  return RunRecord::FromJson(j, file.string());
}

const std::vector<std::string>& PerProcessOptions() {
  static const std::vector<std::string> o = {"--fold",    "--jobs",          "--threads", "--log-level", "--submit",
                                             "--partition", "--time",        "--cpus-per-task", "--mem",
                                             "--account", "--sbatch-arg"};
  return o;
}

const std::vector<std::string>& PerProcessFlags() {
  static const std::vector<std::string> f = {"--json", "--quiet", "-q", "--dry-run"};
  return f;
}

namespace {

toml::table ParseConfig(const std::string& config_toml) {
  try {
    return toml::parse(config_toml);
  } catch (const toml::parse_error& e) {
    throw Error(fmt::format("the merged configuration is not TOML: {}", e.description()));
  }
}

std::string Dump(const toml::table& t) {
  std::ostringstream out;
  out << t << "\n";
  return out.str();
}

}  // namespace

std::string RunConfigToml(const std::string& config_toml, const std::string& experiment) {
  toml::table t = ParseConfig(config_toml);
  std::set<std::string> drop;
  for (const auto& o : PerProcessOptions()) drop.insert(o.substr(2));
  for (const auto& f : PerProcessFlags())
    if (f.rfind("--", 0) == 0) drop.insert(f.substr(2));
  // Only the experiment's own table: the tool's other subcommands list their defaults.
  std::vector<std::string> other_tables;
  for (auto&& [key, node] : t)
    if (node.is_table() && key.str() != experiment) other_tables.emplace_back(key.str());
  for (const auto& key : other_tables) t.erase(key);
  for (const auto& key : drop) t.erase(key);
  if (toml::table* sub = t[experiment].as_table())
    for (const auto& key : drop) sub->erase(key);
  return Dump(t);
}

std::string PlannedRunConfigToml(const std::string& plan_config_toml, const std::string& experiment) {
  toml::table t = ParseConfig(plan_config_toml);
  toml::table planned;
  if (const toml::table* plan = t["plan"].as_table())
    if (const toml::table* inner = (*plan)[experiment].as_table()) planned = *inner;
  t.insert_or_assign(experiment, planned);
  t.erase("plan");
  return Dump(t);
}

int SelectFold(const std::string& fold, std::size_t num_folds) {
  if (fold.empty()) return -1;
  std::string value = fold, source = "--fold";
  if (fold == "env") {
    for (const char* var : {"SLURM_ARRAY_TASK_ID", "HANDPOSE_FOLD"})
      if (const char* v = std::getenv(var)) {
        value = v;
        source = std::string("$") + var;
        break;
      }
    if (value == "env") throw UsageError("--fold env: neither $SLURM_ARRAY_TASK_ID nor $HANDPOSE_FOLD is set");
  }
  std::size_t used = 0;
  int k = -1;
  try {
    k = std::stoi(value, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used != value.size() || k < 0 || static_cast<std::size_t>(k) >= num_folds)
    throw UsageError(fmt::format("{} = '{}': expected a fold index 0..{}", source, value, num_folds - 1));
  return k;
}

std::vector<std::string> MissingFolds(const Plan& plan) {
  std::vector<std::string> missing;
  for (const auto& f : plan.folds)
    if (!eval::FoldComplete(f.dir)) missing.push_back(fmt::format("{} ({})", f.name, f.dir.string()));
  return missing;
}

std::vector<std::string> OwnArgv() {
  std::ifstream f("/proc/self/cmdline", std::ios::binary);
  std::vector<std::string> args;
  std::string a;
  while (std::getline(f, a, '\0')) args.push_back(a);
  if (args.empty()) throw Error("cannot read /proc/self/cmdline to start fold processes");
  return args;
}

std::vector<std::string> EditArgv(const std::vector<std::string>& argv, const std::vector<std::string>& drop,
                                  const std::vector<std::string>& drop_flags,
                                  const std::vector<std::pair<std::string, std::string>>& set) {
  const std::set<std::string> with_value(drop.begin(), drop.end());
  const std::set<std::string> flags(drop_flags.begin(), drop_flags.end());
  std::vector<std::string> out;
  if (!argv.empty()) out.push_back(argv[0]);
  for (std::size_t i = 1; i < argv.size(); ++i) {
    const std::string& a = argv[i];
    const std::string key = a.substr(0, a.find('='));
    if (flags.count(a)) continue;
    if (with_value.count(key)) {
      if (key == a) {  // "--fold 3" or "--networks a b": skip the value(s) too
        if (key == "--networks") {
          while (i + 1 < argv.size() && argv[i + 1].rfind("--", 0) != 0) ++i;
        } else {
          ++i;
        }
      }
      continue;
    }
    out.push_back(a);
  }
  for (const auto& [k, v] : set) {
    out.push_back(k);
    if (!v.empty()) out.push_back(v);
  }
  return out;
}

void RunFoldProcesses(const std::vector<int>& folds, int jobs, const std::function<std::vector<std::string>(int)>& argv_for) {
  const std::string exe = fs::read_symlink("/proc/self/exe").string();
  std::map<pid_t, int> running;
  std::size_t next = 0;
  std::string failure;
  Progress progress("folds", static_cast<std::int64_t>(folds.size()), "folds");
  while (next < folds.size() || !running.empty()) {
    while (failure.empty() && next < folds.size() && static_cast<int>(running.size()) < jobs) {
      const std::vector<std::string> args = argv_for(folds[next]);
      std::vector<char*> cargs;
      for (const auto& a : args) cargs.push_back(const_cast<char*>(a.c_str()));
      cargs.push_back(nullptr);
      const pid_t pid = fork();
      if (pid < 0) throw Error(fmt::format("fork: {}", std::strerror(errno)));
      if (pid == 0) {
        // The parent recorded the run (run.json); a child's own options (stage-1 networks, the
        // second pass's --groups) need not match that record.
        ::setenv("HANDPOSE_CROSSVAL_CHILD", "1", 1);
        execv(exe.c_str(), cargs.data());
        std::_Exit(127);
      }
      LogInfo("fold {}: process {} started", folds[next], pid);
      running[pid] = folds[next++];
    }
    int status = 0;
    const pid_t pid = waitpid(-1, &status, 0);
    if (pid < 0) {
      if (errno == EINTR) continue;  // a signal: the children got it too and save their state
      throw Error(fmt::format("waitpid: {}", std::strerror(errno)));
    }
    const auto it = running.find(pid);
    if (it == running.end()) continue;
    const int fold = it->second;
    running.erase(it);
    progress.Advance();
    if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) {
      const std::string why = WIFEXITED(status) ? fmt::format("exit status {}", WEXITSTATUS(status))
                                                : fmt::format("signal {}", WTERMSIG(status));
      if (failure.empty()) failure = fmt::format("fold {} process failed ({}); its log is in its fold folder", fold, why);
    }
  }
  progress.Finish();
  ThrowIfInterrupted();
  if (!failure.empty()) throw Error(failure);
}

struct LogTee::Impl {
  int saved_stderr = -1;
  int pipe_write = -1;
  std::thread reader;
};

LogTee::LogTee(const fs::path& path) : impl_(std::make_unique<Impl>()) {
  fs::create_directories(path.parent_path());
  const int file = ::open(path.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0644);
  if (file < 0) throw IoError(fmt::format("{}: cannot open the log: {}", path.string(), std::strerror(errno)));
  int fds[2];
  if (::pipe2(fds, O_CLOEXEC) != 0) {
    ::close(file);
    throw IoError(fmt::format("pipe for the log {}: {}", path.string(), std::strerror(errno)));
  }
  std::fflush(stderr);
  impl_->saved_stderr = ::fcntl(2, F_DUPFD_CLOEXEC, 3);
  impl_->pipe_write = fds[1];
  ::dup2(fds[1], 2);
  const int terminal = impl_->saved_stderr;
  impl_->reader = std::thread([read_end = fds[0], file, terminal] {
    char buffer[4096];
    for (;;) {
      const ssize_t n = ::read(read_end, buffer, sizeof buffer);
      if (n < 0 && errno == EINTR) continue;
      if (n <= 0) break;
      for (const int fd : {terminal, file}) {
        ssize_t done = 0;
        while (done < n) {
          const ssize_t w = ::write(fd, buffer + done, static_cast<std::size_t>(n - done));
          if (w < 0 && errno == EINTR) continue;
          if (w <= 0) break;
          done += w;
        }
      }
    }
    ::close(read_end);
    ::close(file);
  });
}

LogTee::~LogTee() {
  std::fflush(stderr);
  ::dup2(impl_->saved_stderr, 2);  // closes the pipe's copy on fd 2
  ::close(impl_->pipe_write);      // the reader sees end of file once children let go too
  if (impl_->reader.joinable()) impl_->reader.join();
  ::close(impl_->saved_stderr);
}

}  // namespace handpose::experiment
