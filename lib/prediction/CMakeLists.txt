# Grasp-prediction networks and training (libtorch). Torch headers are confined to src/;
# the public headers are plain C++ so that eval/export can include them cheaply.
find_package(Torch REQUIRED)
file(GLOB prediction_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
handpose_add_library(prediction
  SOURCES ${prediction_sources}
  DEPS handpose::core handpose::io Eigen3::Eigen
  PRIVATE_DEPS ${TORCH_LIBRARIES} PkgConfig::TOMLPP nlohmann_json::nlohmann_json fmt::fmt)
# The fused LSTM's AVX2+FMA and AVX-512 kernels: only these files get those extensions (and never joins a
# unity batch); lstm_kernel.cpp calls them after a run-time CPU check. GCC 12 warns
# (maybe-uninitialized) inside its own avx512fintrin.h for Eigen's AVX-512 packet code.
if(CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64|AMD64|amd64" AND CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/src/lstm_kernel_avx2.cpp
                              PROPERTIES COMPILE_OPTIONS "-mavx2;-mfma" SKIP_UNITY_BUILD_INCLUSION ON
                                         SKIP_PRECOMPILE_HEADERS ON)
  set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/src/lstm_kernel_avx512.cpp
                              PROPERTIES COMPILE_OPTIONS "-mavx512f;-mavx512vl;-mavx512dq;-mavx512bw;-mavx2;-mfma;-Wno-maybe-uninitialized"
                                         SKIP_UNITY_BUILD_INCLUSION ON SKIP_PRECOMPILE_HEADERS ON)
  target_compile_definitions(handpose_prediction PRIVATE HANDPOSE_PREDICTION_AVX2_KERNEL=1)
endif()
