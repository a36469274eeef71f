#include "testing/testing.hpp"

#include <fcntl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <cstdlib>
#include <fstream>
#include <random>
#include <sstream>
#include <stdexcept>

namespace handpose::testing {
namespace fs = std::filesystem;

TempDir::TempDir() {
  static std::atomic<int> counter{0};
  std::random_device rd;
  path_ = fs::temp_directory_path() /
          ("handpose-test-" + std::to_string(::getpid()) + "-" + std::to_string(counter++) + "-" +
           std::to_string(rd() % 100000));
  fs::create_directories(path_);
}

TempDir::~TempDir() {
  std::error_code ec;
  if (!std::getenv("HANDPOSE_KEEP_TEMP")) fs::remove_all(path_, ec);
}

static fs::path EnvPath(const char* name, const fs::path& fallback) {
  const char* v = std::getenv(name);
  return v && *v ? fs::path(v) : fallback;
}

fs::path SourceDir() { return EnvPath("HANDPOSE_SOURCE_DIR", fs::current_path()); }
fs::path BinDir() { return EnvPath("HANDPOSE_BIN_DIR", fs::current_path() / "bin"); }

fs::path FixturesDir() {
  const fs::path p = EnvPath("HANDPOSE_FIXTURES", SourceDir() / ".." / "shared" / "fixtures");
  if (fs::exists(p / "SOURCES.md")) return fs::weakly_canonical(p);
  return {};
}

ProcessResult RunProcess(const std::vector<std::string>& argv, const std::string& stdin_text) {
  // stdout/stderr go to temp files, so a chatty child can never dead-lock on a full pipe.
  TempDir tmp;
  const std::string out_path = (tmp.path() / "out").string(), err_path = (tmp.path() / "err").string();
  const std::string in_path = (tmp.path() / "in").string();
  WriteText(in_path, stdin_text);
  const pid_t pid = ::fork();
  if (pid < 0) throw std::runtime_error("fork failed");
  if (pid == 0) {
    const int in = ::open(in_path.c_str(), O_RDONLY);
    const int out = ::open(out_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    const int err = ::open(err_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    ::dup2(in, 0);
    ::dup2(out, 1);
    ::dup2(err, 2);
    std::vector<char*> args;
    for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
    args.push_back(nullptr);
    ::execv(args[0], args.data());
    ::_exit(127);
  }
  int status = 0;
  ::waitpid(pid, &status, 0);
  ProcessResult r;
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  r.out = ReadText(out_path);
  r.err = ReadText(err_path);
  return r;
}

ProcessResult RunApp(const std::string& app, const std::vector<std::string>& args) {
  std::vector<std::string> argv{(BinDir() / app).string()};
  argv.insert(argv.end(), args.begin(), args.end());
  return RunProcess(argv);
}

std::string DebianPython() { return fs::exists("/usr/bin/python3") ? "/usr/bin/python3" : ""; }

bool InCi() {
  const char* ci = std::getenv("CI");
  return ci != nullptr && (std::string(ci) == "true" || std::string(ci) == "1");
}

bool DebianPythonHas(const std::string& module) {
  const std::string py = DebianPython();
  if (py.empty()) return false;
  return RunProcess({py, "-c", "import " + module}).exit_code == 0;
}

void WriteText(const fs::path& path, const std::string& text) {
  if (path.has_parent_path()) fs::create_directories(path.parent_path());
  std::ofstream f(path, std::ios::binary);
  f << text;
}

std::string ReadText(const fs::path& path) {
  std::ifstream f(path, std::ios::binary);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

}  // namespace handpose::testing
