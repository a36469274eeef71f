# Checks across every reader of device files (hostile input: bounded messages, limits,
# directories), so they live beside, not inside, one module's tests.
handpose_glob_tests(readers DEPS handpose::mocap handpose::touch handpose::eyetracking)
