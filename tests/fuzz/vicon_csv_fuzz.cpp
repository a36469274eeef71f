// libFuzzer target: handpose::io::ReadViconCsv (contract: fuzz_target.hpp).
#include "fuzz_target.hpp"
#include "handpose/mocap/vicon_csv.hpp"

HANDPOSE_FUZZ_TARGET(vicon_csv) {
  const auto path = handpose::fuzz::WriteInput(data, size, "input.csv");
  handpose::fuzz::Expect([&] {
    handpose::io::ReadViconCsv(path).CheckInvariants("fuzz vicon csv");
  });
  return 0;
}
