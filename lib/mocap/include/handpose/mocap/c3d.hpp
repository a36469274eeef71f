// C3D reader and writer ("The C3D File Format User Guide", c3d.org): Intel,
// DEC (VAX float) and MIPS files, integer and float storage. Points listed in
// POINT:ANGLES/FORCES/MOMENTS/POWERS/SCALARS/REACTIONS/MODELED_MARKERS become model
// outputs; all other points are markers, converted to mm. Analog data is skipped.
#pragma once

#include <filesystem>

#include "handpose/mocap/mocap.hpp"

namespace handpose::io {

// Throws InputError naming the file and the header word / parameter / frame
// that is malformed; IoError when the file cannot be read.
MocapRecording ReadC3d(const std::filesystem::path& path);

struct C3dWriteOptions {
  bool integer_storage = false;  // int16 x scale instead of IEEE float
  // Float storage: |scale| is the residual resolution (residual <= 255 * |scale| mm).
  // Integer storage: 0 picks the finest scale that fits every coordinate.
  double scale = 0.1;
  std::string software_version = "0";  // MANUFACTURER:VERSION_LABEL
};

// Writes an Intel-format C3D atomically. Markers come first, then each 3-component
// model output as a point listed in the POINT group matching its unit (deg ->
// ANGLES, N -> FORCES, N.mm/Nmm -> MOMENTS, W -> POWERS, mm -> MODELED_MARKERS, else
// SCALARS). Invisible samples get residual -1 and zero coordinates.
// Throws InputError when the recording breaks its invariants or a model output
// does not have exactly 3 components.
void WriteC3d(const std::filesystem::path& path, const MocapRecording& recording,
              const C3dWriteOptions& options = {});

}  // namespace handpose::io
