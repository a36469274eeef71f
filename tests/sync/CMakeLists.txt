handpose_glob_tests(sync DEPS handpose::sync handpose::synth handpose::io handpose::mocap handpose::touch handpose::kinematics nlohmann_json::nlohmann_json)
