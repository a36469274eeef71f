# Tests write their own small videos, masks and Darknet models with OpenCV.
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs videoio)
handpose_glob_tests(gaze DEPS handpose::gaze handpose::synth handpose::report opencv_core opencv_imgproc opencv_imgcodecs opencv_videoio)
# The CLI tests run the real tool.
if(TARGET handpose-analyze AND TARGET test_gaze)
  add_dependencies(test_gaze handpose-analyze)
  if(TARGET handpose-synth)
    add_dependencies(test_gaze handpose-synth)
  endif()
endif()
