// Shared steps of the gaze readers (ordering, out-of-frame policy, validity,
// rate detection), so that every format is checked the same way.
#pragma once

#include <string>
#include <vector>

#include "handpose/eyetracking/gaze.hpp"

namespace handpose::io::gaze_detail {

// `labels[i]` names the record of samples[i] ("line 12", "gidx 5006").
// Enforces time order (or sorts, per options), applies the out-of-frame
// policy, refuses a recording without any valid sample and fills
// nominal_rate_hz from the median interval when the reader left it 0.
void Finalise(GazeRecording& recording, std::vector<std::string> labels, const GazeReadOptions& options);

// Median of the positive intervals between consecutive sample times (0 if none).
double MedianIntervalS(const std::vector<GazeSample>& samples);

// Looks for `leaf` in `dir`, then up to two folders above it; "" if absent.
std::filesystem::path FindMetadata(const std::filesystem::path& dir, const std::string& leaf);

}  // namespace handpose::io::gaze_detail
