handpose_glob_tests(mocap DEPS handpose::mocap)
