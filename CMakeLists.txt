cmake_minimum_required(VERSION 3.25)
project(handpose VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)

option(HANDPOSE_BUILD_TESTS "Build the GoogleTest suite" ON)
option(HANDPOSE_BUILD_BENCH "Build the benchmarks in bench/" ON)
option(HANDPOSE_WITH_TORCH "Build the libtorch modules (prediction, export)" ON)
option(HANDPOSE_WERROR "Treat compiler warnings as errors" OFF)
option(HANDPOSE_UNITY_BUILD "Compile the libraries, tools and test executables as unity batches (faster clean builds)" ON)
# The targets that compile as unity batches: the libtorch modules (torch's headers cost ~25 s
# per file) and those whose files share no file-local names; docs/build.md has the measurements.
set(HANDPOSE_UNITY_TARGETS handpose_core handpose_kinematics handpose_cli handpose_report
  handpose_io handpose_mocap handpose_touch handpose_eyetracking handpose_sync handpose_prediction handpose_export
  handpose_estimation handpose_eval handpose_gaze handpose_synth handpose_experiment handpose_runtime_objects
  handpose-analyze handpose-crossval handpose-export handpose-fit handpose-sync handpose-synth handpose-train)
option(HANDPOSE_PCH "Precompile the heavy third-party headers of the test executables" ON)
set(HANDPOSE_SANITIZERS "" CACHE STRING "Semicolon list of sanitizers, e.g. address;undefined")

list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
include(HandposeHelpers)
include(ModuleTests)

find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  # ccache caches compiles that use a precompiled header only with this sloppiness (its
  # manual, "Precompiled headers"); without it those compiles silently bypass the cache.
  set(CMAKE_CXX_COMPILER_LAUNCHER ${CMAKE_COMMAND} -E env CCACHE_SLOPPINESS=pch_defines,time_macros ${CCACHE_PROGRAM})
endif()

find_package(Threads REQUIRED)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(fmt REQUIRED)
find_package(nlohmann_json REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(TOMLPP REQUIRED IMPORTED_TARGET tomlplusplus)

# Version and git commit are regenerated at every build (not only at configure)
# so that provenance never names a stale commit.
add_custom_target(handpose_git_version
  COMMAND ${CMAKE_COMMAND} -DSRC=${CMAKE_CURRENT_SOURCE_DIR}
          -DOUT=${CMAKE_CURRENT_BINARY_DIR}/generated/git_version.cpp
          -DVERSION=${PROJECT_VERSION}
          -P ${CMAKE_CURRENT_SOURCE_DIR}/cmake/GitVersion.cmake
  BYPRODUCTS ${CMAKE_CURRENT_BINARY_DIR}/generated/git_version.cpp
  COMMENT "Stamping git commit")

if(HANDPOSE_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
endif()

add_subdirectory(lib)
add_subdirectory(apps)
if(HANDPOSE_BUILD_TESTS)
  add_subdirectory(tests)
endif()
if(HANDPOSE_BUILD_BENCH)
  find_package(benchmark REQUIRED)
  add_subdirectory(bench)
endif()

include(GNUInstallDirs)
# The shipped configs travel with installed tools (handpose/core/config_dir.hpp looks in
# <prefix>/share/handpose/configs).
install(DIRECTORY configs/ DESTINATION ${CMAKE_INSTALL_DATADIR}/handpose/configs)
