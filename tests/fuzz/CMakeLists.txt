# Fuzz targets (tests/fuzz/README.md): every *_fuzz.cpp is one libFuzzer
# target. Every build compiles them all into handpose-fuzz-replay, and ctest
# replays the committed regression inputs (regressions/<target>/) through the
# same entry points (fuzz/<target>, also under the asan preset). The `fuzz`
# preset (clang, -fsanitize=fuzzer,address,undefined) adds one fuzz_<target>
# executable per target for scripts/fuzz.
option(HANDPOSE_FUZZ "Build the libFuzzer executables (clang only; the fuzz preset)" OFF)
if(NOT TARGET handpose::io OR NOT TARGET handpose::estimation OR NOT TARGET handpose::sync
   OR NOT TARGET handpose::runtime)
  return()
endif()
file(GLOB fuzz_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_fuzz.cpp)
list(SORT fuzz_sources)
set(fuzz_deps handpose::io handpose::mocap handpose::touch handpose::eyetracking handpose::estimation handpose::sync
    handpose::runtime)

add_executable(handpose-fuzz-replay replay_main.cpp fuzz_support.cpp ${fuzz_sources})
target_link_libraries(handpose-fuzz-replay PRIVATE ${fuzz_deps})
target_include_directories(handpose-fuzz-replay PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
handpose_set_warnings(handpose-fuzz-replay)
set_target_properties(handpose-fuzz-replay PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)

foreach(src IN LISTS fuzz_sources)
  get_filename_component(stem ${src} NAME_WE)
  string(REGEX REPLACE "_fuzz$" "" name ${stem})
  if(IS_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/regressions/${name})
    add_test(NAME fuzz/${name} COMMAND handpose-fuzz-replay ${name} ${CMAKE_CURRENT_SOURCE_DIR}/regressions/${name})
    set_tests_properties(fuzz/${name} PROPERTIES LABELS fuzz)
  endif()
  if(HANDPOSE_FUZZ)
    add_executable(fuzz_${name} ${src} fuzz_support.cpp)
    if(name STREQUAL "session_descriptor")
      # Only the descriptor reader of lib/sync: the rest (Ceres, kinematics) is not needed
      # and would triple the instrumented build.
      target_sources(fuzz_${name} PRIVATE ${PROJECT_SOURCE_DIR}/lib/sync/src/descriptor.cpp)
      target_include_directories(fuzz_${name} PRIVATE ${PROJECT_SOURCE_DIR}/lib/sync/include)
      target_link_libraries(fuzz_${name} PRIVATE handpose::io handpose::mocap handpose::touch PkgConfig::TOMLPP)
    elseif(name STREQUAL "h5_files")
      target_link_libraries(fuzz_${name} PRIVATE handpose::io handpose::estimation)
    else()
      target_link_libraries(fuzz_${name} PRIVATE handpose::io handpose::mocap handpose::touch handpose::eyetracking handpose::runtime)
    endif()
    target_include_directories(fuzz_${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
    target_compile_definitions(fuzz_${name} PRIVATE HANDPOSE_LIBFUZZER)
    handpose_set_warnings(fuzz_${name})
    target_compile_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
    target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
    set_target_properties(fuzz_${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/fuzz)
    list(APPEND fuzz_executables fuzz_${name})
  endif()
endforeach()
if(HANDPOSE_FUZZ)
  add_custom_target(fuzz_all DEPENDS ${fuzz_executables})
endif()
