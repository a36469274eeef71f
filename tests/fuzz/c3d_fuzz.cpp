// libFuzzer target: handpose::io::ReadC3d (contract: fuzz_target.hpp).
#include "fuzz_target.hpp"
#include "handpose/mocap/c3d.hpp"

HANDPOSE_FUZZ_TARGET(c3d) {
  const auto path = handpose::fuzz::WriteInput(data, size, "input.c3d");
  handpose::fuzz::Expect([&] {
    handpose::io::ReadC3d(path).CheckInvariants("fuzz c3d");
  });
  return 0;
}
