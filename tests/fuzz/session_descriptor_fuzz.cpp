// libFuzzer target: handpose::sync::ReadSessionDescriptor (session.toml) (contract: fuzz_target.hpp).
#include "fuzz_target.hpp"
#include "handpose/sync/descriptor.hpp"

HANDPOSE_FUZZ_TARGET(session_descriptor) {
  const auto path = handpose::fuzz::WriteInput(data, size, "session.toml");
  handpose::fuzz::Expect([&] {
    handpose::sync::ReadSessionDescriptor(path);
  });
  return 0;
}
