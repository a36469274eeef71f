# handpose-export's library: trained models -> runtime files (lib/runtime's format), ONNX
# ModelProtos (Debian's libonnx) and TorchScript modules.
file(GLOB export_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
# GLOBAL: the imported targets are linked from apps/ and tests/ too (outside this folder).
find_package(Protobuf REQUIRED GLOBAL)
find_package(ONNX REQUIRED CONFIG GLOBAL)
find_package(Torch REQUIRED)
handpose_add_library(export
  SOURCES ${export_sources}
  DEPS handpose::core handpose::touch handpose::estimation handpose::prediction handpose::runtime Eigen3::Eigen
  PRIVATE_DEPS fmt::fmt onnx onnx_proto PkgConfig::TOMLPP ${TORCH_LIBRARIES})
