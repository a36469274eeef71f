add_library(handpose_testing STATIC gtest_main.cpp testing.cpp python_numbers.cpp)
target_include_directories(handpose_testing PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_link_libraries(handpose_testing PUBLIC GTest::gtest Eigen3::Eigen fmt::fmt handpose::core)
handpose_set_warnings(handpose_testing)

# One precompiled header for all test executables (REUSE_FROM in cmake/ModuleTests.cmake):
# precompiling the same third-party headers once per module cost ~15 s of a clean build's
# wall time per test executable (docs/build.md). The donor must be an executable like its
# users, because GCC refuses a PCH made with other -fpic/-fpie settings; users whose flags or
# macros differ (libtorch's) get their own (OWN_PCH in handpose_glob_tests).
add_executable(handpose_test_pch pch_donor.cpp)
target_link_libraries(handpose_test_pch PRIVATE handpose_testing nlohmann_json::nlohmann_json)
handpose_set_warnings(handpose_test_pch)
handpose_test_flags(handpose_test_pch)
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  handpose_precompile_headers(handpose_test_pch ${HANDPOSE_TEST_PCH_HEADERS})
endif()
