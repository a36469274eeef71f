# Hand pose from fingertip contacts (thesis ch. 4): polynomial encodings, finger
# labelling, nearest-neighbour and synergy-IK baselines, model files, evaluation.
find_package(Ceres REQUIRED)
file(GLOB estimation_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
handpose_add_library(estimation
  SOURCES ${estimation_sources}
  DEPS handpose::core handpose::kinematics handpose::io Eigen3::Eigen
  PRIVATE_DEPS Ceres::ceres)
# The quadratic encoding's AVX2+FMA kernel: only this file is compiled for those
# extensions, and quadratic_kernel.cpp calls it after a run-time CPU check, so the library
# still runs on baseline x86-64.
if(CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64|AMD64|amd64" AND CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/src/quadratic_kernel_avx2.cpp
                              PROPERTIES COMPILE_OPTIONS "-mavx2;-mfma" SKIP_UNITY_BUILD_INCLUSION ON)
  target_compile_definitions(handpose_estimation PRIVATE HANDPOSE_ESTIMATION_AVX2_KERNEL=1)
endif()
# Its nanoflann adaptor types live in the anonymous namespace and are members of the
# public class's pimpl; inside a unity batch GCC sees the file as a header and reports
# -Wsubobject-linkage for that, which it rightly does not for a file compiled on its own.
set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/src/nearest_neighbour.cpp PROPERTIES SKIP_UNITY_BUILD_INCLUSION ON)
