# handpose-sync on a simulated 10-minute session (goal: < 1 s without the marker fit),
# and the Ceres marker fit per frame, timed separately.
if(TARGET handpose::sync)
  add_executable(bench_sync ${CMAKE_CURRENT_LIST_DIR}/sync_bench.cpp)
  target_link_libraries(bench_sync PRIVATE benchmark::benchmark handpose::sync handpose::io handpose::mocap handpose::kinematics handpose_testing GTest::gtest)
  target_include_directories(bench_sync PRIVATE ${PROJECT_SOURCE_DIR}/tests/sync ${PROJECT_SOURCE_DIR}/tests)
  target_compile_definitions(bench_sync PRIVATE HANDPOSE_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  handpose_set_warnings(bench_sync)
endif()
