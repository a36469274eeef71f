// libFuzzer target: handpose::io::ReadGraspAnnotations and ReadObjectBoxes (contract: fuzz_target.hpp).
#include "fuzz_target.hpp"
#include "handpose/core/error.hpp"
#include "handpose/io/annotations.hpp"

HANDPOSE_FUZZ_TARGET(annotations) {
  const auto path = handpose::fuzz::WriteInput(data, size, "input.csv");
  handpose::fuzz::Expect([&] {
    try {
      handpose::io::ReadGraspAnnotations(path);
    } catch (const handpose::Error&) {
      // the same bytes as an object-box table below
    }
    handpose::io::ReadObjectBoxes(path);
  });
  return 0;
}
