if(TARGET handpose::experiment)
  handpose_glob_tests(experiment DEPS handpose::experiment handpose::eval handpose::io handpose::report)
  # Starts a real one-node Slurm (scripts/slurm-local) and runs handpose-crossval's folds
  # through it; `ctest -L slurm` picks it out.
  # COST: ctest starts it first. It is the longest entry (~110 s) and mostly waits on the
  # daemons and on job launches, so the other entries run beside it (the presets run three
  # at a time on two cores) instead of after it.
  set_tests_properties(experiment/slurm_cluster PROPERTIES LABELS "experiment;slurm" TIMEOUT 900 COST 100000)
  # GCC 12 at -O3 reports false -Wstringop-overflow / -Warray-bounds inside libstdc++'s
  # string copies (a memcpy bound above PTRDIFF_MAX) in the shared test data headers
  # (../prediction/toy_grasps.hpp) once the test PCH is in; the same family as the
  # -Wrestrict false positive of GCC PR 105651 that handpose_set_warnings already disables.
  if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 13)
    target_compile_options(test_experiment PRIVATE -Wno-stringop-overflow -Wno-array-bounds)
  endif()
  if(TARGET handpose-crossval)
    add_dependencies(test_experiment handpose-crossval)
  endif()
endif()
