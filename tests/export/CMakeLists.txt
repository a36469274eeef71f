# lib/export needs libtorch; without it (-DHANDPOSE_WITH_TORCH=OFF) these tests are not built.
if(NOT TARGET handpose::export)
  return()
endif()
find_package(Torch REQUIRED)
handpose_glob_tests(export OWN_PCH DEPS handpose::export handpose::estimation handpose::prediction handpose::runtime handpose::io
  nlohmann_json::nlohmann_json ${TORCH_LIBRARIES})
foreach(t IN ITEMS test_export)
  if(TARGET ${t})
    add_dependencies(${t} handpose_runtime_shared)
    target_compile_definitions(${t} PRIVATE HANDPOSE_RUNTIME_SO="$<TARGET_FILE:handpose_runtime_shared>"
      $<$<BOOL:${HANDPOSE_SANITIZERS}>:HANDPOSE_SANITIZED_BUILD=1>)
  endif()
endforeach()
if(TARGET test_export AND TARGET handpose-export)
  add_dependencies(test_export handpose-export)
endif()
