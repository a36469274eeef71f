// libFuzzer target: handpose::io::ReadGazeCsv (generic mapping) (contract: fuzz_target.hpp).
#include "fuzz_target.hpp"
#include "handpose/eyetracking/gaze.hpp"

HANDPOSE_FUZZ_TARGET(gaze_csv) {
  const auto path = handpose::fuzz::WriteInput(data, size, "input.csv");
  handpose::fuzz::Expect([&] {
    handpose::io::GazeCsvMapping m;
    m.time_column = "t";
    m.x_column = "x";
    m.y_column = "y";
    m.confidence_column = "c";
    handpose::io::GazeReadOptions o;
    o.metadata_dir = path.parent_path();
    handpose::io::ReadGazeCsv(path, m, o);
  });
  return 0;
}
