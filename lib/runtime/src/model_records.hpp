// What both model readers need of a runtime file's records: one error wording (file, record,
// expectation, what was found) and the single-string record.
#pragma once

#include <string>

#include "handpose/runtime/runtime_file.hpp"
#include "handpose/runtime/status.hpp"

namespace handpose::runtime {

[[noreturn]] inline void Bad(const RuntimeFile& f, const std::string& record, const std::string& expected,
                             const std::string& got) {
  throw RuntimeError(Status::kFormat, f.source + ": record " + record + ": expected " + expected + ", got " + got);
}

inline const std::string& OneString(const RuntimeFile& f, const std::string& name) {
  return f.Get(name, DType::kStrings, {1}).strings[0];
}

}  // namespace handpose::runtime
