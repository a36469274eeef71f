# One folder per tool (apps/<tool>/CMakeLists.txt calls handpose_add_app).
file(GLOB app_dirs LIST_DIRECTORIES true ${CMAKE_CURRENT_SOURCE_DIR}/*)
list(SORT app_dirs)
foreach(dir IN LISTS app_dirs)
  if(IS_DIRECTORY ${dir} AND EXISTS ${dir}/CMakeLists.txt)
    add_subdirectory(${dir})
  endif()
endforeach()
# `handpose-apps` builds the tools and nothing else (no tests, no benchmarks): what the
# main job runs, about half of a full build.
get_property(handpose_app_targets GLOBAL PROPERTY HANDPOSE_APPS)
add_custom_target(handpose-apps DEPENDS ${handpose_app_targets})
