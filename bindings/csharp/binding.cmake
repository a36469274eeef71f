# Builds the C# binding (bindings/csharp/src) with Debian's Mono compiler into
# <build>/csharp/Handpose.Runtime.dll, and assembles the Unity package
# <build>/unity/com.handpose.runtime (bindings/unity/com.handpose.runtime + the binding
# sources + the portable native library). Included by tests/runtime and bench; the
# binding needs nothing but the shared library at run time. The variables are set in every
# including directory; the targets are made once.
find_program(HANDPOSE_MCS mcs)
find_program(HANDPOSE_MONO mono)
set(HANDPOSE_CSHARP_DIR ${CMAKE_BINARY_DIR}/csharp)
# mcs's "latest" is C# 7.2 plus the pattern-based fixed statement (fixed over Span<T>),
# which the binding uses; see docs/unity.md for the features Mono 6.8 has and lacks. The XML
# documentation file is written (IntelliSense in Unity/IDEs) without requiring a comment on
# every member (-nowarn:1591,1573).
set(HANDPOSE_MCS_FLAGS -nologo -unsafe -langversion:latest -warnaserror -optimize+)
file(GLOB HANDPOSE_CSHARP_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_LIST_DIR}/src/*.cs)

# The native library the C# side loads: the portable copy (what the Unity package ships)
# where it is built, else the regular one.
if(TARGET handpose_runtime_portable)
  set(HANDPOSE_CSHARP_NATIVE handpose_runtime_portable)
else()
  set(HANDPOSE_CSHARP_NATIVE handpose_runtime_shared)
endif()

if(TARGET handpose_csharp)
  # made by an earlier include
elseif(HANDPOSE_MCS AND HANDPOSE_MONO)
  add_custom_command(OUTPUT ${HANDPOSE_CSHARP_DIR}/Handpose.Runtime.dll
    COMMAND ${CMAKE_COMMAND} -E make_directory ${HANDPOSE_CSHARP_DIR}
    COMMAND ${HANDPOSE_MCS} ${HANDPOSE_MCS_FLAGS} -target:library -nowarn:1591,1573
            -doc:${HANDPOSE_CSHARP_DIR}/Handpose.Runtime.xml
            -out:${HANDPOSE_CSHARP_DIR}/Handpose.Runtime.dll ${HANDPOSE_CSHARP_SOURCES}
    DEPENDS ${HANDPOSE_CSHARP_SOURCES}
    COMMENT "mcs: Handpose.Runtime.dll" VERBATIM)
  add_custom_target(handpose_csharp ALL DEPENDS ${HANDPOSE_CSHARP_DIR}/Handpose.Runtime.dll)
  add_dependencies(handpose_csharp ${HANDPOSE_CSHARP_NATIVE})

  # handpose_csharp_exe(NAME SOURCES...): a console program referencing the binding.
  function(handpose_csharp_exe name)
    add_custom_command(OUTPUT ${HANDPOSE_CSHARP_DIR}/${name}.exe
      COMMAND ${HANDPOSE_MCS} ${HANDPOSE_MCS_FLAGS} -r:${HANDPOSE_CSHARP_DIR}/Handpose.Runtime.dll
              -out:${HANDPOSE_CSHARP_DIR}/${name}.exe ${ARGN}
      DEPENDS ${ARGN} ${HANDPOSE_CSHARP_DIR}/Handpose.Runtime.dll
      COMMENT "mcs: ${name}.exe" VERBATIM)
    add_custom_target(${name} ALL DEPENDS ${HANDPOSE_CSHARP_DIR}/${name}.exe)
    add_dependencies(${name} handpose_csharp)
  endfunction()
else()
  message(STATUS "mcs/mono not found (scripts/install-deps installs mono-mcs, mono-runtime): C# binding not built, its tests skip")
endif()

# The Unity package, ready for "Add package from disk" (docs/unity.md).
set(HANDPOSE_UNITY_PACKAGE ${CMAKE_BINARY_DIR}/unity/com.handpose.runtime)
if(TARGET handpose_unity_package)
  return()
endif()
set(unity_src ${PROJECT_SOURCE_DIR}/bindings/unity/com.handpose.runtime)
file(GLOB_RECURSE unity_files CONFIGURE_DEPENDS ${unity_src}/*)
set(unity_commands)
foreach(f IN LISTS unity_files HANDPOSE_CSHARP_SOURCES)
  if(f IN_LIST HANDPOSE_CSHARP_SOURCES)
    get_filename_component(leaf ${f} NAME)
    set(rel Runtime/Binding/${leaf})
  else()
    file(RELATIVE_PATH rel ${unity_src} ${f})
  endif()
  list(APPEND unity_commands COMMAND ${CMAKE_COMMAND} -E copy_if_different ${f} ${HANDPOSE_UNITY_PACKAGE}/${rel})
endforeach()
if(TARGET handpose_runtime_portable)
  list(APPEND unity_commands COMMAND ${CMAKE_COMMAND} -E copy_if_different $<TARGET_FILE:handpose_runtime_portable>
       ${HANDPOSE_UNITY_PACKAGE}/Runtime/Plugins/Linux/x86_64/libhandpose_runtime.so)
endif()
set(unity_depends ${unity_files} ${HANDPOSE_CSHARP_SOURCES})
if(TARGET handpose_runtime_portable)
  list(APPEND unity_depends handpose_runtime_portable)
endif()
add_custom_command(OUTPUT ${CMAKE_BINARY_DIR}/unity/package.stamp ${unity_commands}
  COMMAND ${CMAKE_COMMAND} -E touch ${CMAKE_BINARY_DIR}/unity/package.stamp
  DEPENDS ${unity_depends}
  COMMENT "Unity package in ${HANDPOSE_UNITY_PACKAGE}" VERBATIM)
add_custom_target(handpose_unity_package ALL DEPENDS ${CMAKE_BINARY_DIR}/unity/package.stamp)
