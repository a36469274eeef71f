add_library(handpose_testing STATIC gtest_main.cpp testing.cpp python_numbers.cpp)
target_include_directories(handpose_testing PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_link_libraries(handpose_testing PUBLIC GTest::gtest Eigen3::Eigen fmt::fmt handpose::core)
handpose_set_warnings(handpose_testing)
