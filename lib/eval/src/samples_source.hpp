// What an error message calls a samples set: its file, or "<memory>" for one built in code.
#pragma once

#include <string>

#include "handpose/io/grasp_samples.hpp"

namespace handpose::eval {

inline std::string SourceOf(const io::GraspSamples& s) { return s.source.empty() ? "<memory>" : s.source; }

}  // namespace handpose::eval
