# Streaming runtime latency (per-frame p50/p99, labelling events included, on a replayed
# simulated and synchronised session) and file sizes.
if(TARGET handpose_export)
  add_executable(bench_runtime ${CMAKE_CURRENT_LIST_DIR}/runtime_bench.cpp)
  target_link_libraries(bench_runtime PRIVATE benchmark::benchmark handpose::runtime handpose::export
    handpose::estimation handpose::kinematics handpose::synth handpose::sync)
  handpose_set_warnings(bench_runtime)
endif()
