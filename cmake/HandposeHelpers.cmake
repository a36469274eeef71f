# handpose_add_library(NAME SOURCES ... DEPS ... [PRIVATE_DEPS ...])
#   Target handpose_NAME, alias handpose::NAME, public headers in include/.
# handpose_add_test(MODULE NAME SOURCES ... DEPS ... [LABELS ...])
#   One gtest binary per file group; ctest name MODULE/NAME.
# handpose_add_app(NAME SOURCES ... DEPS ...)
#   Executable NAME (e.g. handpose-sync) in <build>/bin.

function(handpose_set_warnings target)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wpedantic)
  # GCC 12 reports false -Wrestrict positives inside libstdc++'s string
  # concatenation at -O2/-O3 (GCC PR 105651); the warning says nothing about our code.
  if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 13)
    target_compile_options(${target} PRIVATE -Wno-restrict)
  endif()
  if(HANDPOSE_WERROR)
    target_compile_options(${target} PRIVATE -Werror)
  endif()
  if(HANDPOSE_SANITIZERS)
    list(JOIN HANDPOSE_SANITIZERS "," san)
    target_compile_options(${target} PRIVATE -fsanitize=${san} -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
    target_link_options(${target} PUBLIC -fsanitize=${san})
  endif()
endfunction()

# Build-time levers, measured in docs/build.md: a library's sources compile as unity
# batches (its third-party headers, torch's above all, are parsed once per batch instead of
# once per file, and identical template instantiations are compiled once).
# HANDPOSE_UNITY_BUILD=OFF restores one object per source, e.g. to find an error's file faster.
# Only the targets in HANDPOSE_UNITY_TARGETS (top-level CMakeLists.txt): a unity batch puts
# several files in one translation unit, so file-local helpers with the same name in two
# files of a target (two helpers named ParseDouble, ...) would collide.
function(handpose_speed_up_build target)
  if(HANDPOSE_UNITY_BUILD AND target IN_LIST HANDPOSE_UNITY_TARGETS)
    set_target_properties(${target} PROPERTIES UNITY_BUILD ON UNITY_BUILD_BATCH_SIZE 16)
  endif()
endfunction()

# handpose_precompile_headers(TARGET HEADER ...): a precompiled header of the heavy
# third-party headers that most of TARGET's files include anyway (tests: gtest, Eigen, json).
function(handpose_precompile_headers target)
  if(HANDPOSE_PCH)
    target_precompile_headers(${target} PRIVATE ${ARGN})
  endif()
endfunction()

function(handpose_add_library name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS;PRIVATE_DEPS" ${ARGN})
  set(target handpose_${name})
  if(ARG_SOURCES)
    add_library(${target} STATIC ${ARG_SOURCES})
    target_include_directories(${target} PUBLIC
      $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
      $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>
      PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
    target_link_libraries(${target} PUBLIC ${ARG_DEPS} PRIVATE ${ARG_PRIVATE_DEPS})
    handpose_set_warnings(${target})
    handpose_speed_up_build(${target})
  else()
    add_library(${target} INTERFACE)
    target_include_directories(${target} INTERFACE
      $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
    target_link_libraries(${target} INTERFACE ${ARG_DEPS})
  endif()
  add_library(handpose::${name} ALIAS ${target})
endfunction()

function(handpose_add_test module name)
  cmake_parse_arguments(ARG "" "TIMEOUT" "SOURCES;DEPS;LABELS" ${ARGN})
  set(target test_${module}_${name})
  add_executable(${target} ${ARG_SOURCES})
  target_link_libraries(${target} PRIVATE ${ARG_DEPS} handpose_testing GTest::gtest)
  handpose_set_warnings(${target})
  set_target_properties(${target} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
  add_test(NAME ${module}/${name} COMMAND ${target})
  if(NOT ARG_TIMEOUT)
    set(ARG_TIMEOUT 300)
  endif()
  set_tests_properties(${module}/${name} PROPERTIES TIMEOUT ${ARG_TIMEOUT}
    LABELS "${module};${ARG_LABELS}"
    ENVIRONMENT "HANDPOSE_SOURCE_DIR=${PROJECT_SOURCE_DIR};HANDPOSE_BIN_DIR=${CMAKE_BINARY_DIR}/bin")
endfunction()

function(handpose_add_app name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS" ${ARGN})
  # A tool whose sources are still being written is skipped with a warning instead
  # of failing the whole configure (its CLI tests then fail visibly).
  if(NOT ARG_SOURCES)
    message(WARNING "${name}: no sources yet; tool not built")
    return()
  endif()
  foreach(src IN LISTS ARG_SOURCES)
    if(NOT IS_ABSOLUTE ${src})
      set(src ${CMAKE_CURRENT_SOURCE_DIR}/${src})
    endif()
    if(NOT EXISTS ${src})
      message(WARNING "${name}: source ${src} missing; tool not built")
      return()
    endif()
  endforeach()
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_DEPS})
  handpose_set_warnings(${name})
  handpose_speed_up_build(${name})
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
  install(TARGETS ${name} RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
  set_property(GLOBAL APPEND PROPERTY HANDPOSE_APPS ${name})
endfunction()
