# The experiment layer: cross-validation plans, one fold at a time, merging and the
# reports, for the estimation (ch. 4) and grasp (ch. 6-7) experiments, on one process,
# on N local processes or as a Slurm array. Predictors are found by name in a registry;
# the libtorch networks register themselves only when prediction is built.
file(GLOB experiment_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
handpose_add_library(experiment SOURCES ${experiment_sources}
  DEPS handpose::core handpose::io handpose::report handpose::eval handpose::estimation
       handpose::kinematics Eigen3::Eigen
  PRIVATE_DEPS nlohmann_json::nlohmann_json fmt::fmt PkgConfig::TOMLPP)
if(experiment_sources AND TARGET handpose::prediction)
  target_link_libraries(handpose_experiment PRIVATE handpose::prediction)
  target_compile_definitions(handpose_experiment PRIVATE HANDPOSE_EXPERIMENT_WITH_PREDICTION=1)
endif()
# The chapter-4 report's fixed prose lives in templates/estimation_report.md (Markdown, easier
# to read and edit than C++ literals); it is embedded so that the tool needs no data files.
if(TARGET handpose_experiment)
  set(template ${CMAKE_CURRENT_SOURCE_DIR}/templates/estimation_report.md)
  set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${template})
  file(READ ${template} HANDPOSE_ESTIMATION_REPORT_TEMPLATE)
  configure_file(templates/embed.inc.in ${CMAKE_CURRENT_BINARY_DIR}/generated/estimation_report_template.inc @ONLY)
  target_include_directories(handpose_experiment PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/generated)
endif()
