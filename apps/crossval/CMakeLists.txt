# handpose-crossval: one subcommand per experiment (estimation here; grasp and merge are
# added beside it). Every *_command.cpp in this folder is part of the tool.
file(GLOB crossval_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
handpose_add_app(handpose-crossval SOURCES ${crossval_sources}
  DEPS handpose::cli handpose::estimation handpose::kinematics handpose::io handpose::report handpose::eval)
# grasp trains the networks through prediction's plain-C++ API when libtorch is built.
if(TARGET handpose-crossval AND TARGET handpose::prediction)
  target_link_libraries(handpose-crossval PRIVATE handpose::prediction)
  target_compile_definitions(handpose-crossval PRIVATE HANDPOSE_CROSSVAL_WITH_PREDICTION=1)
endif()
