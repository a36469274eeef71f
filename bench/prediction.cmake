# Grasp-network training throughput: our gaze LSTM against the same network in PyTorch
# (Debian's /usr/bin/python3, same data, same threads; goal >= 1.0x), and hand-image epochs
# with and without the frozen-backbone feature cache.
if(TARGET handpose::prediction)
  add_executable(bench_prediction ${CMAKE_CURRENT_LIST_DIR}/prediction_bench.cpp)
  target_link_libraries(bench_prediction PRIVATE benchmark::benchmark handpose::prediction handpose::io)
  handpose_set_warnings(bench_prediction)
endif()
# Training throughput of the LSTM networks: fused LSTM vs torch::nn::LSTM vs PyTorch-Python
# (bench/training_peer.py), one table with the ratios (issue 15 goal: fused >= 3x Python).
if(TARGET handpose::prediction)
  add_executable(bench_training ${CMAKE_CURRENT_LIST_DIR}/training_bench.cpp)
  target_link_libraries(bench_training PRIVATE handpose::prediction handpose::io fmt::fmt)
  target_compile_definitions(bench_training PRIVATE HANDPOSE_BENCH_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  handpose_set_warnings(bench_training)
endif()
