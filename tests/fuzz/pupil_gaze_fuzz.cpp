// libFuzzer target: handpose::io::ReadPupilGazeCsv (gaze_positions.csv) (contract: fuzz_target.hpp).
#include "fuzz_target.hpp"
#include "handpose/eyetracking/gaze.hpp"

HANDPOSE_FUZZ_TARGET(pupil_gaze) {
  const auto path = handpose::fuzz::WriteInput(data, size, "gaze_positions.csv");
  handpose::fuzz::Expect([&] {
    handpose::io::GazeReadOptions o;
    o.frame_size = handpose::io::FrameSize{1280, 720};
    o.metadata_dir = path.parent_path();
    handpose::io::ReadPupilGazeCsv(path, o);
  });
  return 0;
}
