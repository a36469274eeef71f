// libFuzzer target: handpose::io::ReadPupilInfo (info.player.json) (contract: fuzz_target.hpp).
#include "fuzz_target.hpp"
#include "handpose/eyetracking/gaze.hpp"

HANDPOSE_FUZZ_TARGET(pupil_info) {
  const auto path = handpose::fuzz::WriteInput(data, size, "info.player.json");
  handpose::fuzz::Expect([&] {
    handpose::io::ReadPupilInfo(path);
  });
  return 0;
}
