handpose_glob_tests(touch DEPS handpose::touch)
