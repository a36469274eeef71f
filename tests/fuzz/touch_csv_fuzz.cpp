// libFuzzer target: handpose::io::ReadTouchCsv (contract: fuzz_target.hpp).
#include "fuzz_target.hpp"
#include "handpose/touch/touch_log.hpp"

HANDPOSE_FUZZ_TARGET(touch_csv) {
  const auto path = handpose::fuzz::WriteInput(data, size, "input.csv");
  handpose::fuzz::Expect([&] {
    handpose::io::ReadTouchCsv(path, handpose::io::DeviceGeometry::IPad2());
  });
  return 0;
}
