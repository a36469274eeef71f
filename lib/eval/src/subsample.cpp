#include "handpose/eval/subsample.hpp"

#include <cstdlib>

#include <fmt/format.h>

#include "handpose/core/error.hpp"

namespace handpose::eval {

io::GraspSamples SubsampleFrames(const io::GraspSamples& s, int stride) {
  if (stride < 1) throw UsageError(fmt::format("--frame-stride: expected >= 1, got {}", stride));
  if (stride == 1) return s;
  const std::int64_t n = s.size();
  std::vector<bool> keep(static_cast<std::size_t>(n), false);
  for (const io::TrialSpan& span : io::TrialSpans(s)) {
    const std::int32_t first = s.frame_index[static_cast<std::size_t>(span.begin)];
    for (std::int64_t r = span.begin; r < span.end; ++r)
      keep[static_cast<std::size_t>(r)] = (s.frame_index[static_cast<std::size_t>(r)] - first) % stride == 0;
  }
  // Snap each run's touching point to its nearest kept frame.
  std::vector<std::int32_t> touch = s.touch_frame;
  for (std::int64_t b = 0; b < n;) {
    std::int64_t e = b + 1;
    const auto ub = static_cast<std::size_t>(b);
    while (e < n && s.trial[static_cast<std::size_t>(e)] == s.trial[ub] && s.touch_frame[static_cast<std::size_t>(e)] == s.touch_frame[ub]) ++e;
    const std::int32_t t = s.touch_frame[ub];
    if (t >= 0) {
      std::int32_t best = -1;
      for (std::int64_t r = b; r < e; ++r) {
        const auto u = static_cast<std::size_t>(r);
        if (keep[u] && (best < 0 || std::abs(s.frame_index[u] - t) < std::abs(best - t))) best = s.frame_index[u];
      }
      if (best >= 0)
        for (std::int64_t r = b; r < e; ++r) touch[static_cast<std::size_t>(r)] = best;
    }
    b = e;
  }
  // The snapped touching points of the kept rows replace the selected ones.
  std::vector<std::int32_t> kept_touch;
  for (std::size_t r = 0; r < keep.size(); ++r)
    if (keep[r]) kept_touch.push_back(touch[r]);
  io::GraspSamples o = io::SelectRows(s, keep);
  o.touch_frame = std::move(kept_touch);
  io::ValidateGraspSamples(o);
  return o;
}

}  // namespace handpose::eval
