# Synchronisation of a motion capture with a tablet's touch log (thesis §4.4, docs/sync.md).
find_package(Ceres REQUIRED)
file(GLOB sync_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
if(NOT sync_sources)
  return()
endif()
handpose_add_library(sync
  SOURCES ${sync_sources}
  DEPS handpose::core handpose::kinematics handpose::io handpose::mocap handpose::touch Eigen3::Eigen
  PRIVATE_DEPS Ceres::ceres fmt::fmt PkgConfig::TOMLPP)
