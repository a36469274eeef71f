# Estimation benchmarks (thesis Table 4.3 and the speed goals of docs/estimation.md).
add_executable(bench_estimation ${CMAKE_CURRENT_LIST_DIR}/estimation_bench.cpp)
target_link_libraries(bench_estimation PRIVATE benchmark::benchmark handpose::estimation handpose::kinematics)
# The synthetic session generator is shared with the tests.
target_include_directories(bench_estimation PRIVATE ${PROJECT_SOURCE_DIR}/tests/estimation)
target_compile_definitions(bench_estimation PRIVATE HANDPOSE_BENCH_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
handpose_set_warnings(bench_estimation)
# The quadratic fit against numpy and scikit-learn in one run (bench/fit_peer.py).
add_executable(bench_fit ${CMAKE_CURRENT_LIST_DIR}/fit_bench.cpp)
target_link_libraries(bench_fit PRIVATE handpose::estimation handpose::kinematics)
target_include_directories(bench_fit PRIVATE ${PROJECT_SOURCE_DIR}/tests/estimation)
target_compile_definitions(bench_fit PRIVATE HANDPOSE_BENCH_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
handpose_set_warnings(bench_fit)
