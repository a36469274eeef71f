handpose_add_library(core
  SOURCES src/error.cpp src/logging.cpp src/sha256.cpp src/atomic_file.cpp src/provenance.cpp
          src/rng.cpp src/units.cpp src/threads.cpp src/progress.cpp src/input_limits.cpp src/text_fields.cpp src/config_keys.cpp src/config_dir.cpp src/unique_names.cpp
          ${CMAKE_BINARY_DIR}/generated/git_version.cpp
  DEPS fmt::fmt nlohmann_json::nlohmann_json Threads::Threads)
add_dependencies(handpose_core handpose_git_version)
# The last place ShippedConfigDir() looks (config_dir.hpp): the source tree's configs/.
target_compile_definitions(handpose_core PRIVATE HANDPOSE_SOURCE_CONFIG_DIR="${PROJECT_SOURCE_DIR}/configs")
