#include "handpose/core/config_dir.hpp"

#include <unistd.h>

#include <cstdlib>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "handpose/core/error.hpp"

#ifndef HANDPOSE_SOURCE_CONFIG_DIR
#define HANDPOSE_SOURCE_CONFIG_DIR ""
#endif

namespace handpose {
namespace fs = std::filesystem;

namespace {

fs::path Executable() {
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  return ec ? fs::path() : exe;
}

// A configs folder is one that holds the hand models every tool needs.
bool IsConfigDir(const fs::path& dir) {
  std::error_code ec;
  return !dir.empty() && fs::is_directory(dir / "hand", ec);
}

}  // namespace

fs::path ShippedConfigDir() {
  if (const char* env = std::getenv("HANDPOSE_CONFIG_DIR"); env != nullptr && *env != '\0') {
    if (!IsConfigDir(env))
      throw ConfigError(fmt::format("HANDPOSE_CONFIG_DIR={}: not a handpose configs folder (no hand/ in it)", env));
    return fs::weakly_canonical(env);
  }
  std::vector<fs::path> tried;
  const fs::path exe = Executable();
  if (!exe.empty()) {
    tried.push_back(exe.parent_path().parent_path() / "share" / "handpose" / "configs");
    tried.push_back(exe.parent_path().parent_path().parent_path().parent_path() / "configs");
  }
  tried.emplace_back(HANDPOSE_SOURCE_CONFIG_DIR);
  for (const fs::path& dir : tried)
    if (IsConfigDir(dir)) return fs::weakly_canonical(dir);
  std::string list;
  for (const fs::path& dir : tried) list += (list.empty() ? "" : ", ") + dir.string();
  throw ConfigError(fmt::format("no shipped configs folder found (tried {}); set HANDPOSE_CONFIG_DIR", list));
}

fs::path ShippedConfig(const fs::path& relative) {
  const fs::path path = ShippedConfigDir() / relative;
  std::error_code ec;
  const fs::path cwd = fs::current_path(ec);
  if (ec) return path;
  const fs::path inside = path.lexically_relative(fs::weakly_canonical(cwd, ec));
  if (!ec && !inside.empty() && *inside.begin() != "..") return inside;
  return path;
}

std::string ShippedConfigOrDefault(const fs::path& relative) {
  try {
    return ShippedConfig(relative).string();
  } catch (const ConfigError&) {
    return (fs::path("configs") / relative).string();
  }
}

}  // namespace handpose
