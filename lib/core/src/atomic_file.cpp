#include "handpose/core/atomic_file.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstring>
#include <fstream>
#include <sstream>

#include <fmt/format.h>

#include "handpose/core/error.hpp"

namespace handpose {
namespace {
std::atomic<int> g_counter{0};
}

AtomicOutput::AtomicOutput(std::filesystem::path final_path) : final_path_(std::move(final_path)) {
  std::error_code ec;
  if (final_path_.has_parent_path()) {
    std::filesystem::create_directories(final_path_.parent_path(), ec);
    if (ec) throw IoError(fmt::format("{}: cannot create folder: {}", final_path_.parent_path().string(), ec.message()));
  }
  temp_path_ = final_path_;
  temp_path_ += fmt::format(".tmp-{}-{}", ::getpid(), g_counter++);
}

AtomicOutput::~AtomicOutput() {
  if (!committed_) {
    std::error_code ec;
    std::filesystem::remove(temp_path_, ec);
  }
}

void AtomicOutput::Commit() {
  const int fd = ::open(temp_path_.c_str(), O_RDONLY);
  if (fd < 0) throw IoError(fmt::format("{}: temporary output vanished before commit", temp_path_.string()));
  ::fsync(fd);
  ::close(fd);
  std::error_code ec;
  std::filesystem::rename(temp_path_, final_path_, ec);
  if (ec) throw IoError(fmt::format("{}: cannot move output into place: {}", final_path_.string(), ec.message()));
  committed_ = true;
}

void WriteFileAtomic(const std::filesystem::path& path, std::string_view content) {
  AtomicOutput out(path);
  {
    std::ofstream f(out.temp_path(), std::ios::binary | std::ios::trunc);
    if (!f) throw IoError(fmt::format("{}: cannot open for writing: {}", out.temp_path().string(), std::strerror(errno)));
    f.write(content.data(), static_cast<std::streamsize>(content.size()));
    f.flush();
    if (!f) throw IoError(fmt::format("{}: write failed (disk full?)", out.temp_path().string()));
  }
  out.Commit();
}

std::string ReadFile(const std::filesystem::path& path) {
  // A directory opens as an empty stream on Linux: say what it is, not "empty file".
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec))
    throw IoError(fmt::format("{}: is a directory, expected a file", path.string()));
  std::ifstream f(path, std::ios::binary);
  if (!f) throw IoError(fmt::format("{}: cannot open: {}", path.string(),
                                    std::filesystem::exists(path) ? "permission denied" : "no such file"));
  std::ostringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

}  // namespace handpose
