# A small tool built on the CLI layer alone, so the layer's behaviour is tested
# through a real binary (exit codes, stderr, stdout JSON) independent of any app.
add_executable(handpose-cli-demo cli_demo_app.cpp)
target_link_libraries(handpose-cli-demo PRIVATE handpose::cli)
handpose_set_warnings(handpose-cli-demo)
set_target_properties(handpose-cli-demo PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
handpose_glob_tests(cli DEPS handpose::cli)
foreach(t cli/app)
  if(TEST ${t})
    set_property(TEST ${t} APPEND PROPERTY ENVIRONMENT "HANDPOSE_CLI_DEMO=$<TARGET_FILE:handpose-cli-demo>")
  endif()
endforeach()
add_dependencies(test_cli handpose-cli-demo)
