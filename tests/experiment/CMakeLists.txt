if(TARGET handpose::experiment)
  handpose_glob_tests(experiment DEPS handpose::experiment handpose::eval handpose::io handpose::report)
  # Starts a real one-node Slurm (scripts/slurm-local) and runs handpose-crossval's folds
  # through it; `ctest -L slurm` picks it out.
  set_tests_properties(experiment/slurm_cluster PROPERTIES LABELS "experiment;slurm" TIMEOUT 900)
  if(TARGET handpose-crossval)
    add_dependencies(test_experiment handpose-crossval)
  endif()
endif()
