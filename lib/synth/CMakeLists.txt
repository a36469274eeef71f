# Simulators that write recordings in the real device formats, ground truth apart.
find_package(OpenCV REQUIRED core imgproc imgcodecs videoio)
file(GLOB synth_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
if(NOT synth_sources)
  return()
endif()
handpose_add_library(synth
  SOURCES ${synth_sources}
  DEPS handpose::core handpose::kinematics handpose::io handpose::mocap handpose::touch handpose::eyetracking Eigen3::Eigen
  PRIVATE_DEPS fmt::fmt opencv_core opencv_imgproc opencv_imgcodecs opencv_videoio PkgConfig::TOMLPP)
