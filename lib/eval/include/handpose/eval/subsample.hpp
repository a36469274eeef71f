// Temporal subsampling of grasp samples (`handpose-crossval grasp --frame-stride K`): every
// K-th video frame of each trial, as if recorded at fps / K. Used by the main experiment job to
// cut training cost; sequence windows then span K times more time per frame (callers scale L).
#pragma once

#include "handpose/io/grasp_samples.hpp"

namespace handpose::eval {

// Keeps the rows whose frame_index − (the trial's first frame_index) is a multiple of `stride`
// (>= 1; 1 = unchanged copy). A touching point (touch_frame >= 0, shared by a contiguous run of
// rows) that falls on a dropped frame moves to the nearest kept frame of that run (ties: the
// earlier), so Fig. 6.18 and the touch accuracy stay defined; it moves by at most stride / 2
// frames. Throws UsageError for stride < 1.
io::GraspSamples SubsampleFrames(const io::GraspSamples& samples, int stride);

}  // namespace handpose::eval
