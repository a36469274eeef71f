// libFuzzer target: handpose::io::ReadLeapRecording (contract: fuzz_target.hpp).
#include "fuzz_target.hpp"
#include "handpose/mocap/leap.hpp"

HANDPOSE_FUZZ_TARGET(leap) {
  const auto path = handpose::fuzz::WriteInput(data, size, "input.json");
  handpose::fuzz::Expect([&] {
    handpose::io::ReadLeapRecording(path);
  });
  return 0;
}
