// One libFuzzer entry point per reader (tests/fuzz/*_fuzz.cpp). Built with
// HANDPOSE_LIBFUZZER (the `fuzz` preset) a target file defines
// LLVMFuzzerTestOneInput; in every other build the same function registers
// itself with the replay driver (replay_main.cpp), which feeds the committed
// regression inputs to it under ctest. The contract a target checks:
//   * the reader returns, or throws a handpose::Error (InputError, IoError, ...);
//   * an error message stays short (file content is quoted with a bound);
//   * what it returns keeps its own invariants (e.g. MocapRecording::CheckInvariants).
// Anything else (another exception type, a sanitizer report, a crash) is a finding.
#pragma once

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>

namespace handpose::fuzz {

using Entry = int (*)(const std::uint8_t* data, std::size_t size);

// Registers `entry` under `name` for the replay driver; returns true.
bool Register(const char* name, Entry entry);
// The registered entry, nullptr when unknown; and every registered name.
Entry Find(const std::string& name);
std::string Names();

// Writes the input to this process's scratch file named `leaf` (the extension
// picks the reader in format-dispatching functions) and returns its path.
std::filesystem::path WriteInput(const std::uint8_t* data, std::size_t size, const std::string& leaf);
// Removes the scratch folder (the replay driver's last step).
void RemoveScratch();

// Runs `read`; returns normally for success and for a handpose::Error with a
// bounded message, aborts (a finding) for anything else.
void Expect(const std::function<void()>& read);

}  // namespace handpose::fuzz

#ifdef HANDPOSE_LIBFUZZER
#define HANDPOSE_FUZZ_TARGET(name)                                                         \
  static int name##_entry(const std::uint8_t* data, std::size_t size);                    \
  extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {     \
    return name##_entry(data, size);                                                       \
  }                                                                                        \
  static int name##_entry(const std::uint8_t* data, std::size_t size)
#else
#define HANDPOSE_FUZZ_TARGET(name)                                                         \
  static int name##_entry(const std::uint8_t* data, std::size_t size);                    \
  [[maybe_unused]] static const bool name##_registered = ::handpose::fuzz::Register(#name, name##_entry); \
  static int name##_entry(const std::uint8_t* data, std::size_t size)
#endif
