// Qualisys Track Manager TSV export (3D data): key/value header lines
// (NO_OF_FRAMES, FREQUENCY, NO_OF_MARKERS, MARKER_NAMES, ...), optional
// "Frame  Time  <name> X ..." column row, then X/Y/Z in mm per marker.
#pragma once

#include <filesystem>

#include "handpose/mocap/mocap.hpp"

namespace handpose::io {

// Zero triplets and empty cells become invisible samples (counted in repairs).
// Throws InputError naming file, line and column.
MocapRecording ReadQualisysTsv(const std::filesystem::path& path);

}  // namespace handpose::io
