// libFuzzer target: handpose::io::ReadSmiText (contract: fuzz_target.hpp).
#include "fuzz_target.hpp"
#include "handpose/eyetracking/gaze.hpp"

HANDPOSE_FUZZ_TARGET(smi) {
  const auto path = handpose::fuzz::WriteInput(data, size, "input.txt");
  handpose::fuzz::Expect([&] {
    handpose::io::GazeReadOptions o;
    o.metadata_dir = path.parent_path();
    handpose::io::ReadSmiText(path, o);
  });
  return 0;
}
