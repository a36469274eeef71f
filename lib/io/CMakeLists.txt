# handpose's own files: the HDF5 dataset files (sessions, models, samples, predictions;
# docs/data-format.md), .npy arrays, grasp samples and grasp annotations. Links HDF5 only;
# the readers of device files are the mocap, touch and eyetracking modules.
find_package(HDF5 REQUIRED COMPONENTS C CXX)
handpose_add_library(io
  SOURCES src/annotations.cpp src/grasp_samples.cpp src/h5_file.cpp src/npy.cpp
  DEPS handpose::core Eigen3::Eigen ${HDF5_CXX_LIBRARIES} ${HDF5_LIBRARIES})
target_include_directories(handpose_io SYSTEM PUBLIC ${HDF5_INCLUDE_DIRS})
target_compile_definitions(handpose_io PUBLIC ${HDF5_DEFINITIONS})
