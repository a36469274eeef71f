# Egocentric video, gaze preprocessing into grasp samples, hand segmentation, object
# detection and fixation analysis (thesis ch. 5-6). OpenCV stays private: the public
# headers use plain buffers, so prediction can include them without OpenCV.
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs videoio ml dnn)
file(GLOB gaze_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
if(NOT gaze_sources)
  return()  # module not written yet
endif()
handpose_add_library(gaze
  SOURCES ${gaze_sources}
  DEPS handpose::core handpose::io handpose::mocap handpose::eyetracking Eigen3::Eigen
  PRIVATE_DEPS fmt::fmt opencv_core opencv_imgproc opencv_imgcodecs opencv_videoio opencv_ml opencv_dnn
               PkgConfig::TOMLPP)
