# Multi-touch logs: TUIO 1.1 over OSC (liblo) and the touch CSV into one TouchLog of contacts
# and frames (docs/touch-formats.md).
pkg_check_modules(LIBLO REQUIRED IMPORTED_TARGET liblo)
handpose_add_library(touch
  SOURCES src/touch_log.cpp src/touch_log_csv.cpp src/tuio.cpp
  DEPS handpose::core Eigen3::Eigen
  PRIVATE_DEPS PkgConfig::LIBLO)
