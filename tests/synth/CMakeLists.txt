handpose_glob_tests(synth DEPS handpose::synth handpose::io handpose::mocap handpose::touch handpose::eyetracking handpose::kinematics)
