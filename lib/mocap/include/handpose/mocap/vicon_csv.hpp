// Vicon Nexus CSV export: "Trajectories" and "Model Outputs" blocks (modern
// layout with Sub Frame and units rows, and the legacy "TRAJECTORIES"/"Field #"
// layout); "Devices" and other blocks are skipped. Empty cells are gaps.
#pragma once

#include <filesystem>

#include "handpose/mocap/mocap.hpp"

namespace handpose::io {

// Throws InputError naming file, line and column of the offending cell.
MocapRecording ReadViconCsv(const std::filesystem::path& path);

// Writes the modern Nexus layout atomically: a Trajectories block (mm) and, when
// present, a Model Outputs block; numbers in shortest round-trip form, gaps empty.
// Labels get "subject:" when metadata.subject is set.
void WriteViconCsv(const std::filesystem::path& path, const MocapRecording& recording);

}  // namespace handpose::io
