// The shipped configuration folder (configs/: hand models, marker maps, simulator
// parameters, training configs), found one way by every module and tool, from any working
// directory and from an installed location (docs/cli.md, "Shipped configs"):
//   1. $HANDPOSE_CONFIG_DIR, when set (must exist);
//   2. <exe>/../share/handpose/configs: an installed tool (cmake --install);
//   3. <exe>/../../../configs: a tool or test of a build tree (build/<preset>/{bin,tests}/);
//   4. the source tree this library was built from (compiled in).
#pragma once

#include <filesystem>

namespace handpose {

// The folder; throws ConfigError naming every place tried when none holds configs/hand.
std::filesystem::path ShippedConfigDir();

// A file or folder in it ("hand/default-48dof.toml"), relative to the working directory
// when it lies inside it (so outputs record "configs/hand/..." when run from the
// repository root, as a user would type it), else absolute.
std::filesystem::path ShippedConfig(const std::filesystem::path& relative);

// ShippedConfig(relative) as a string, or "configs/<relative>" when no configs folder is
// found (an option's default must not throw; using it then fails naming that path).
std::string ShippedConfigOrDefault(const std::filesystem::path& relative);

}  // namespace handpose
