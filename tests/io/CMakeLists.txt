if(TARGET handpose::io)
  handpose_glob_tests(io DEPS handpose::io handpose::eyetracking)  # eyetracking: npy_test reads Pupil timestamps through it
endif()
