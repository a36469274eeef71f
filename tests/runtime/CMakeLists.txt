handpose_glob_tests(runtime DEPS handpose::runtime handpose::io handpose::touch)
# A real C client of the shared library, compiled as C.
add_executable(runtime_c_client c_client.c)
set_target_properties(runtime_c_client PROPERTIES LINKER_LANGUAGE C C_STANDARD 99 C_STANDARD_REQUIRED ON
  RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
target_link_libraries(runtime_c_client PRIVATE handpose::runtime_shared)
target_compile_options(runtime_c_client PRIVATE -Wall -Wextra -Wpedantic $<$<BOOL:${HANDPOSE_WERROR}>:-Werror>)
if(TARGET test_runtime)
  add_dependencies(test_runtime runtime_c_client)
  target_compile_definitions(test_runtime PRIVATE
    HANDPOSE_C_CLIENT="$<TARGET_FILE:runtime_c_client>")
endif()
# The same for grasp prediction.
add_executable(runtime_c_predict_client c_predict_client.c)
set_target_properties(runtime_c_predict_client PROPERTIES LINKER_LANGUAGE C C_STANDARD 99 C_STANDARD_REQUIRED ON
  RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
target_link_libraries(runtime_c_predict_client PRIVATE handpose::runtime_shared)
target_compile_options(runtime_c_predict_client PRIVATE -Wall -Wextra -Wpedantic $<$<BOOL:${HANDPOSE_WERROR}>:-Werror>)
if(TARGET test_runtime)
  add_dependencies(test_runtime runtime_c_predict_client)
  target_compile_definitions(test_runtime PRIVATE
    HANDPOSE_C_PREDICT_CLIENT="$<TARGET_FILE:runtime_c_predict_client>")
endif()
include(${CMAKE_CURRENT_LIST_DIR}/csharp.cmake)
if(TARGET test_runtime)  # no_allocation_test.cpp counts heap allocations
  target_sources(test_runtime PRIVATE ${PROJECT_SOURCE_DIR}/tests/testing/counting_allocator.cpp)
endif()
