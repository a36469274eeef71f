# Modules in dependency order: a module may use only those listed before it.
#   core -> kinematics -> io -> cli -> report -> synth -> sync -> estimation -> gaze
#   -> prediction (libtorch) -> eval -> experiment -> runtime (Eigen only) -> export (libtorch)
set(HANDPOSE_MODULES core kinematics io cli report synth sync estimation gaze prediction eval experiment runtime export)
set(HANDPOSE_TORCH_MODULES prediction export)
foreach(module IN LISTS HANDPOSE_MODULES)
  if(module IN_LIST HANDPOSE_TORCH_MODULES AND NOT HANDPOSE_WITH_TORCH)
    continue()
  endif()
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${module}/CMakeLists.txt)
    add_subdirectory(${module})
  endif()
endforeach()
