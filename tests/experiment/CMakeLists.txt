if(TARGET handpose::experiment)
  handpose_glob_tests(experiment DEPS handpose::experiment handpose::eval handpose::io handpose::report)
endif()
