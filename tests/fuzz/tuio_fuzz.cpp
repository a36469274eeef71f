// libFuzzer target: handpose::io::ReadTuioLog (SLIP/OSC touch logs) (contract: fuzz_target.hpp).
#include "fuzz_target.hpp"
#include "handpose/touch/tuio.hpp"

HANDPOSE_FUZZ_TARGET(tuio) {
  const auto path = handpose::fuzz::WriteInput(data, size, "input.osc");
  handpose::fuzz::Expect([&] {
    handpose::io::ReadTuioLog(path, handpose::io::DeviceGeometry::IPad2());
  });
  return 0;
}
