# C# vs C++ per-frame latency of the runtime (csharp_runtime_bench.cpp drives
# csharp_runtime_bench.cs under Mono). Needs handpose_export (libtorch) and Mono.
include(${PROJECT_SOURCE_DIR}/bindings/csharp/binding.cmake)
if(TARGET handpose_export AND TARGET handpose_csharp)
  handpose_csharp_exe(handpose_csharp_bench ${CMAKE_CURRENT_LIST_DIR}/csharp_runtime_bench.cs)
  add_executable(bench_runtime_csharp ${CMAKE_CURRENT_LIST_DIR}/csharp_runtime_bench.cpp)
  target_link_libraries(bench_runtime_csharp PRIVATE handpose::runtime handpose::export handpose::estimation
    handpose::synth handpose::sync)
  target_include_directories(bench_runtime_csharp PRIVATE ${PROJECT_SOURCE_DIR}/tests/runtime)
  target_compile_definitions(bench_runtime_csharp PRIVATE
    HANDPOSE_MONO="${HANDPOSE_MONO}"
    HANDPOSE_CSHARP_BENCH="${HANDPOSE_CSHARP_DIR}/handpose_csharp_bench.exe"
    HANDPOSE_CSHARP_NATIVE_DIR="$<TARGET_FILE_DIR:${HANDPOSE_CSHARP_NATIVE}>")
  add_dependencies(bench_runtime_csharp handpose_csharp_bench)
  handpose_set_warnings(bench_runtime_csharp)
endif()
