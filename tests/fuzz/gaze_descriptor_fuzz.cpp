// libFuzzer target: handpose::io::ReadGaze on a recording descriptor (.toml) (contract: fuzz_target.hpp).
#include "fuzz_target.hpp"
#include "handpose/eyetracking/gaze.hpp"

HANDPOSE_FUZZ_TARGET(gaze_descriptor) {
  const auto path = handpose::fuzz::WriteInput(data, size, "recording.toml");
  handpose::fuzz::Expect([&] {
    handpose::io::ReadGaze(path);
  });
  return 0;
}
