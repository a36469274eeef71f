# handpose_glob_tests(MODULE DEPS ...): every *_test.cpp in the calling folder goes into
# ONE test executable, test_MODULE, and each file stays its own ctest entry,
# MODULE/<file stem without _test>, which runs only that file's test suites through a
# GoogleTest filter. New test files need no CMake edit.
#
# Why one executable per module: linking was a third of a clean build's critical path
# (86 executables, each linking the module's static libraries and their third-party
# closure); per-file ctest names keep `ctest -R module/name`, timeouts and labels as they were.
#
# The filter is read from the file's TEST/TEST_F/TEST_P/TYPED_TEST lines, so two files of
# one module must not define the same suite (checked here), and a file with no suite is a
# configure error rather than a ctest entry that runs nothing. A run that selects no test
# fails too ("Running 0 tests").
set(HANDPOSE_TEST_PCH_HEADERS <gtest/gtest.h> <Eigen/Core> <nlohmann/json.hpp> <fmt/format.h>
  <filesystem> <string> <vector> <map> <memory> <functional>)

# handpose_test_flags(TARGET): what every test executable (and the PCH donor) compiles with.
function(handpose_test_flags target)
  # With gtest's headers first (the PCH), GCC 12 inlines libstdc++'s basic_string move into
  # tests/estimation/cli_test.cpp differently and reports a -Warray-bounds false positive
  # inside char_traits::copy, and -Wstringop-overflow with it (the family of the -Wrestrict
  # one in HandposeHelpers).
  if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 13)
    target_compile_options(${target} PRIVATE -Wno-array-bounds -Wno-stringop-overflow)
  endif()
endfunction()

function(handpose_glob_tests module)
  cmake_parse_arguments(ARG "OWN_PCH" "" "DEPS" ${ARGN})
  file(GLOB test_files CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
  list(SORT test_files)
  if(NOT test_files)
    return()
  endif()
  set(target test_${module})
  add_executable(${target} ${test_files})
  target_link_libraries(${target} PRIVATE ${ARG_DEPS} handpose_testing GTest::gtest)
  handpose_set_warnings(${target})
  set_target_properties(${target} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
  # Unity batches: a test file costs ~1.4 s before its first line (loading the PCH) and
  # instantiates the same gtest/fmt/json templates as its neighbours. Test files share
  # helper names (two MakeFolds in tests/eval, ...), so each file's anonymous namespace holds
  # a namespace HANDPOSE_TEST_FILE_ID, unique per file in a unity batch (CMake defines it
  # before each file) and empty otherwise: unqualified lookup finds the file's own helper
  # first, and a use of another file's helper cannot happen silently.
  if(HANDPOSE_UNITY_BUILD)
    set_target_properties(${target} PROPERTIES UNITY_BUILD ON UNITY_BUILD_BATCH_SIZE 8
      UNITY_BUILD_UNIQUE_ID HANDPOSE_TEST_FILE_ID)
  else()
    target_compile_definitions(${target} PRIVATE HANDPOSE_TEST_FILE_ID=)
  endif()
  # The headers nearly every test file parses are precompiled, once for all test executables
  # (handpose_test_pch, tests/testing). libtorch's interface defines _GLIBCXX_USE_CXX11_ABI,
  # which libstdc++'s headers read, so GCC refuses the shared PCH for a module that links it
  # (OWN_PCH: its own, as before); clang refuses any command-line macro difference.
  if(ARG_OWN_PCH OR NOT CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
    handpose_precompile_headers(${target} ${HANDPOSE_TEST_PCH_HEADERS})
  elseif(HANDPOSE_PCH)
    target_precompile_headers(${target} REUSE_FROM handpose_test_pch)
  endif()
  handpose_test_flags(${target})

  set(seen_suites "")
  foreach(file IN LISTS test_files)
    get_filename_component(stem ${file} NAME_WE)
    string(REGEX REPLACE "_test$" "" name ${stem})
    file(STRINGS ${file} suite_lines REGEX "^[ \t]*(TEST|TEST_F|TEST_P|TYPED_TEST|TYPED_TEST_P)\\(")
    set(patterns "")
    foreach(line IN LISTS suite_lines)
      string(REGEX MATCH "^[ \t]*([A-Z_]+)\\([ \t]*([A-Za-z0-9_]+)" _ "${line}")
      set(macro ${CMAKE_MATCH_1})
      set(suite ${CMAKE_MATCH_2})
      if(macro STREQUAL "TEST_P")
        set(pattern "*/${suite}.*")           # Prefix/Suite.Name/param
      elseif(macro MATCHES "^TYPED_TEST")
        set(pattern "${suite}/*")             # Suite/N.Name
      else()
        set(pattern "${suite}.*")
      endif()
      if(NOT pattern IN_LIST patterns)
        list(APPEND patterns ${pattern})
      endif()
    endforeach()
    if(NOT patterns)
      message(FATAL_ERROR "${file}: no TEST/TEST_F/TEST_P/TYPED_TEST found; every *_test.cpp must define a suite")
    endif()
    file(STRINGS ${file} file_namespace REGEX "^namespace HANDPOSE_TEST_FILE_ID {$")
    if(NOT file_namespace)
      message(FATAL_ERROR "${file}: no 'namespace HANDPOSE_TEST_FILE_ID {' line; every *_test.cpp puts its "
                          "tests and helpers in it, inside its anonymous namespace (cmake/ModuleTests.cmake, unity batches)")
    endif()
    foreach(pattern IN LISTS patterns)
      list(FIND seen_suites "${pattern}" where)
      if(NOT where EQUAL -1)
        message(FATAL_ERROR "${file}: suite pattern '${pattern}' is also defined by another file of "
                            "tests/${module}; suite names must be unique within a module (one executable)")
      endif()
      list(APPEND seen_suites "${pattern}")
    endforeach()
    list(JOIN patterns ":" filter)
    add_test(NAME ${module}/${name} COMMAND ${target} --gtest_filter=${filter})
    set_tests_properties(${module}/${name} PROPERTIES TIMEOUT 300
      LABELS "${module}"
      FAIL_REGULAR_EXPRESSION "Running 0 tests from 0 test suites"
      ENVIRONMENT "HANDPOSE_SOURCE_DIR=${PROJECT_SOURCE_DIR};HANDPOSE_BIN_DIR=${CMAKE_BINARY_DIR}/bin")
  endforeach()
endfunction()
