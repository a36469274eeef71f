if(TARGET handpose::kinematics)
  handpose_glob_tests(kinematics DEPS handpose::kinematics)
  # forward_kinematics_test.cpp proves the hot path allocates nothing.
  target_sources(test_kinematics PRIVATE ${PROJECT_SOURCE_DIR}/tests/testing/counting_allocator.cpp)
endif()
