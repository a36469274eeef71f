# Checks that hold for every tool (docs/cli.md), run against the real binaries.
if(TARGET handpose-apps AND TARGET handpose::eval)
  handpose_glob_tests(apps DEPS handpose::eval handpose::io)
  add_dependencies(test_apps handpose-apps)
endif()
