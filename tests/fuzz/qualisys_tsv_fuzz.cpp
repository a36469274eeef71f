// libFuzzer target: handpose::io::ReadQualisysTsv (contract: fuzz_target.hpp).
#include "fuzz_target.hpp"
#include "handpose/mocap/qualisys_tsv.hpp"

HANDPOSE_FUZZ_TARGET(qualisys_tsv) {
  const auto path = handpose::fuzz::WriteInput(data, size, "input.tsv");
  handpose::fuzz::Expect([&] {
    handpose::io::ReadQualisysTsv(path).CheckInvariants("fuzz qualisys tsv");
  });
  return 0;
}
