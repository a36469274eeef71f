handpose_glob_tests(eyetracking DEPS handpose::eyetracking handpose::gaze)  # gaze: the Pupil test checks DropLowConfidence on real data too
