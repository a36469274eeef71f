# Modules in dependency order: a module may use only those listed before it (the real
# graph is the table in docs/architecture.md, checked against these CMake files by the
# ctest architecture/module_graph).
set(HANDPOSE_MODULES core kinematics io mocap touch eyetracking cli report synth sync estimation gaze prediction eval
    experiment runtime export)
set(HANDPOSE_TORCH_MODULES prediction export)
foreach(module IN LISTS HANDPOSE_MODULES)
  if(module IN_LIST HANDPOSE_TORCH_MODULES AND NOT HANDPOSE_WITH_TORCH)
    continue()
  endif()
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${module}/CMakeLists.txt)
    add_subdirectory(${module})
  endif()
endforeach()
