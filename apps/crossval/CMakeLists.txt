# handpose-crossval: maps each subcommand's options to lib/experiment and prints the summary.
file(GLOB crossval_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
handpose_add_app(handpose-crossval SOURCES ${crossval_sources} DEPS handpose::cli handpose::experiment)
