// libFuzzer target: handpose::io::ReadTobiiLivedata (livedata.json, plain or gzip) (contract: fuzz_target.hpp).
#include "fuzz_target.hpp"
#include "handpose/eyetracking/gaze.hpp"

HANDPOSE_FUZZ_TARGET(tobii) {
  const auto path = handpose::fuzz::WriteInput(data, size, "livedata.json");
  handpose::fuzz::Expect([&] {
    handpose::io::GazeReadOptions o;
    o.metadata_dir = path.parent_path();  // not the folders above the scratch file
    handpose::io::ReadTobiiLivedata(path, o);
  });
  return 0;
}
