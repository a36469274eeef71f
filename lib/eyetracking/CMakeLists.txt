# Eye-tracker exports: Pupil Core, Tobii Pro Glasses 2 (livedata.json.gz: zlib), SMI text,
# generic gaze CSV and the gaze recording descriptor (TOML) into one GazeRecording
# (docs/gaze-formats.md). Pupil's timestamps are .npy arrays, read with io.
find_package(ZLIB REQUIRED)
handpose_add_library(eyetracking
  SOURCES src/gaze_generic_csv.cpp src/gaze_pupil.cpp src/gaze_recording.cpp src/gaze_smi.cpp src/gaze_tobii.cpp
  DEPS handpose::core handpose::io Eigen3::Eigen
  PRIVATE_DEPS PkgConfig::TOMLPP ZLIB::ZLIB)
