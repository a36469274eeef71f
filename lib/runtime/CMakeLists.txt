# Runtime for VR/game applications (Eigen + the C++ standard library only): runtime-file
# container, streaming estimation and the C ABI. handpose_runtime (static, C++ API) is what
# export and the tests use; libhandpose_runtime.so is the installed C ABI (handpose_runtime.h)
# with hidden visibility, so only the hp_* symbols are exported. Both are made of one set of
# objects (compiled once, PIC, hidden visibility: the static archive's users link it into
# executables, where visibility changes nothing).
#
# This file is also a project of its own, for packaging the native library without the rest
# of the toolkit (configure needs only a compiler, CMake and Eigen; docs/unity.md):
#   cmake -S lib/runtime -B build/runtime -DCMAKE_BUILD_TYPE=Release -DHANDPOSE_RUNTIME_PORTABLE=ON
#   cmake --build build/runtime
if(CMAKE_SOURCE_DIR STREQUAL CMAKE_CURRENT_SOURCE_DIR)
  cmake_minimum_required(VERSION 3.25)
  project(handpose_runtime VERSION 0.1.0 LANGUAGES CXX)
  set(CMAKE_CXX_STANDARD 20)
  set(CMAKE_CXX_STANDARD_REQUIRED ON)
  set(CMAKE_CXX_EXTENSIONS OFF)
  find_package(Threads REQUIRED)
  find_package(Eigen3 3.4 REQUIRED NO_MODULE)
  list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/../../cmake)
  include(HandposeHelpers)
endif()
include(GNUInstallDirs)
# A second copy of the shared library with libstdc++ and libgcc linked in (its only NEEDED
# entries are libc and libm), for engines such as Unity that load plugins on machines whose
# libstdc++ may be older than the build machine's. It is linked from the same objects.
option(HANDPOSE_RUNTIME_PORTABLE "Also link <build>/unity/native/libhandpose_runtime.so with static libstdc++/libgcc" ON)

file(GLOB runtime_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(handpose_runtime_objects OBJECT ${runtime_sources})
set_target_properties(handpose_runtime_objects PROPERTIES
  POSITION_INDEPENDENT_CODE ON
  C_VISIBILITY_PRESET hidden
  CXX_VISIBILITY_PRESET hidden
  VISIBILITY_INLINES_HIDDEN ON)
target_include_directories(handpose_runtime_objects
  PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>
  PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(handpose_runtime_objects PUBLIC Eigen3::Eigen)
handpose_set_warnings(handpose_runtime_objects)
handpose_speed_up_build(handpose_runtime_objects)

add_library(handpose_runtime STATIC $<TARGET_OBJECTS:handpose_runtime_objects>)
add_library(handpose::runtime ALIAS handpose_runtime)
target_include_directories(handpose_runtime PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(handpose_runtime PUBLIC Eigen3::Eigen)
if(HANDPOSE_SANITIZERS)
  list(JOIN HANDPOSE_SANITIZERS "," san)
  target_link_options(handpose_runtime PUBLIC -fsanitize=${san})
endif()

# The shared C ABI library: only hp_* leaves it (no libstdc++ template instantiations either).
function(handpose_runtime_shared_library target)
  add_library(${target} SHARED $<TARGET_OBJECTS:handpose_runtime_objects>)
  set_target_properties(${target} PROPERTIES
    OUTPUT_NAME handpose_runtime
    VERSION ${PROJECT_VERSION}
    SOVERSION ${PROJECT_VERSION_MAJOR}
    PUBLIC_HEADER ${CMAKE_CURRENT_SOURCE_DIR}/include/handpose_runtime.h)
  target_include_directories(${target} PUBLIC
    $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
  # Eigen is header-only: nothing of it is needed at link or install time.
  target_link_libraries(${target} PRIVATE Threads::Threads)
  target_link_options(${target} PRIVATE -Wl,--no-undefined
    -Wl,--version-script=${CMAKE_CURRENT_SOURCE_DIR}/src/exports.map)
  set_property(TARGET ${target} APPEND PROPERTY LINK_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/exports.map)
  # As for every handpose target, executables linking it get the sanitizer runtimes too.
  if(HANDPOSE_SANITIZERS)
    list(JOIN HANDPOSE_SANITIZERS "," san)
    target_link_options(${target} PUBLIC -fsanitize=${san})
  endif()
endfunction()

handpose_runtime_shared_library(handpose_runtime_shared)
add_library(handpose::runtime_shared ALIAS handpose_runtime_shared)
install(TARGETS handpose_runtime_shared
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
  PUBLIC_HEADER DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})

# Sanitizer runtimes cannot be linked statically into a plugin: no portable copy then.
if(HANDPOSE_RUNTIME_PORTABLE AND NOT HANDPOSE_SANITIZERS)
  handpose_runtime_shared_library(handpose_runtime_portable)
  # A plugin is loaded by its file name (DllImport "handpose_runtime"): no version suffixes.
  set_target_properties(handpose_runtime_portable PROPERTIES
    VERSION "" SOVERSION "" NO_SONAME ON
    LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/unity/native)
  target_link_options(handpose_runtime_portable PRIVATE -static-libstdc++ -static-libgcc)
endif()
