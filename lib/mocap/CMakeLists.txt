# Motion-capture and hand-tracking recordings: C3D, Vicon Nexus CSV, Qualisys TSV and Leap
# Motion JSON into one MocapRecording (docs/mocap-formats.md). Links nothing beyond core.
handpose_add_library(mocap
  SOURCES src/c3d.cpp src/leap.cpp src/mocap.cpp src/qualisys_tsv.cpp src/subject_prefix.cpp src/vicon_csv.cpp
  DEPS handpose::core Eigen3::Eigen)
