handpose_glob_tests(eval DEPS handpose::eval handpose::report handpose::io)
# The CLI test runs the real tool.
if(TARGET handpose-crossval AND TARGET test_eval)
  add_dependencies(test_eval handpose-crossval)
endif()
