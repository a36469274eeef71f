if(TARGET handpose::experiment)
  handpose_glob_tests(experiment DEPS handpose::experiment handpose::eval handpose::io handpose::report)
  # Starts a real one-node Slurm (scripts/slurm-local); `ctest -L slurm` picks it out.
  set_tests_properties(experiment/slurm_cluster PROPERTIES LABELS "experiment;slurm" TIMEOUT 900)
endif()
