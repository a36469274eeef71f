handpose_glob_tests(eyetracking DEPS handpose::eyetracking)
