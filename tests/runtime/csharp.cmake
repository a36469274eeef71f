# The C# binding under Debian's Mono: the console client (csharp_client.cs) driven by
# csharp_client_test.cpp, and the native-library packaging checks (native_packaging_test.cpp).
include(${PROJECT_SOURCE_DIR}/bindings/csharp/binding.cmake)
if(TARGET handpose_csharp)
  handpose_csharp_exe(handpose_csharp_client ${CMAKE_CURRENT_LIST_DIR}/csharp_client.cs)
endif()
if(TARGET test_runtime)
  target_link_libraries(test_runtime PRIVATE handpose::estimation handpose::eval)
  target_compile_definitions(test_runtime PRIVATE
    HANDPOSE_MONO="${HANDPOSE_MONO}"
    HANDPOSE_CSHARP_CLIENT="$<$<TARGET_EXISTS:handpose_csharp_client>:${HANDPOSE_CSHARP_DIR}/handpose_csharp_client.exe>"
    HANDPOSE_CSHARP_NATIVE_DIR="$<TARGET_FILE_DIR:${HANDPOSE_CSHARP_NATIVE}>"
    HANDPOSE_RUNTIME_HEADER="${PROJECT_SOURCE_DIR}/lib/runtime/include/handpose_runtime.h"
    $<$<BOOL:${HANDPOSE_SANITIZERS}>:HANDPOSE_SANITIZED_BUILD=1>)
  if(TARGET handpose_csharp_client)
    add_dependencies(test_runtime handpose_csharp_client)
  endif()
  foreach(app handpose-synth handpose-sync handpose-fit handpose-export handpose-analyze handpose-train)
    if(TARGET ${app})
      add_dependencies(test_runtime ${app})
    endif()
  endforeach()
endif()
if(TARGET test_runtime)
  set(portable_so "")
  if(TARGET handpose_runtime_portable)
    set(portable_so "$<TARGET_FILE:handpose_runtime_portable>")
  endif()
  add_dependencies(test_runtime handpose_runtime_shared handpose_unity_package)
  target_compile_definitions(test_runtime PRIVATE
    HANDPOSE_RUNTIME_SO="$<TARGET_FILE:handpose_runtime_shared>"
    HANDPOSE_RUNTIME_PORTABLE_SO="${portable_so}"
    HANDPOSE_UNITY_PACKAGE="${HANDPOSE_UNITY_PACKAGE}"
    HANDPOSE_RUNTIME_HEADER="${PROJECT_SOURCE_DIR}/lib/runtime/include/handpose_runtime.h"
    $<$<BOOL:${HANDPOSE_SANITIZERS}>:HANDPOSE_SANITIZED_BUILD=1>)
endif()
# The Unity package's scripts type-check against compile-only UnityEngine stand-ins
# (unity_stub.cs): Unity cannot run here, but a script that does not compile is caught.
if(TARGET handpose_csharp)
  set(unity_pkg ${PROJECT_SOURCE_DIR}/bindings/unity/com.handpose.runtime)
  set(stub_dir ${CMAKE_CURRENT_BINARY_DIR}/unity_stub)
  string(JOIN " " mcs_flags ${HANDPOSE_MCS_FLAGS})
  add_test(NAME runtime/unity_package_compiles COMMAND /bin/sh -c
    "mkdir -p ${stub_dir} && ${HANDPOSE_MCS} -nologo -target:library -out:${stub_dir}/UnityEngine.dll ${CMAKE_CURRENT_SOURCE_DIR}/unity_stub.cs && ${HANDPOSE_MCS} ${mcs_flags} -target:library -r:${stub_dir}/UnityEngine.dll -out:${stub_dir}/package.dll ${PROJECT_SOURCE_DIR}/bindings/csharp/src/*.cs ${unity_pkg}/Runtime/*.cs '${unity_pkg}/Samples~'/*/*.cs")
  set_tests_properties(runtime/unity_package_compiles PROPERTIES TIMEOUT 120 LABELS runtime)
endif()
