handpose_glob_tests(estimation DEPS handpose::estimation handpose::report)
# The CLI tests run the real tools.
foreach(app handpose-fit handpose-crossval)
  if(TARGET ${app} AND TARGET test_estimation)
    add_dependencies(test_estimation ${app})
  endif()
endforeach()
