// libFuzzer target: handpose::io::ReadNpy (contract: fuzz_target.hpp).
#include "fuzz_target.hpp"
#include "handpose/io/npy.hpp"

HANDPOSE_FUZZ_TARGET(npy) {
  const auto path = handpose::fuzz::WriteInput(data, size, "input.npy");
  handpose::fuzz::Expect([&] {
    handpose::io::ReadNpy(path);
  });
  return 0;
}
