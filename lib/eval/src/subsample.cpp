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
  io::GraspSamples o;
  o.class_names = s.class_names;
  o.trial_names = s.trial_names;
  o.subject_names = s.subject_names;
  o.object_names = s.object_names;
  o.provenance = s.provenance;
  o.source = s.source;
  o.image_height = s.image_height;
  o.image_width = s.image_width;
  o.crop_height = s.crop_height;
  o.crop_width = s.crop_width;
  const std::size_t image_px = static_cast<std::size_t>(s.image_height) * s.image_width * 3;
  const std::size_t crop_px = static_cast<std::size_t>(s.crop_height) * s.crop_width * 3;
  std::vector<Eigen::Index> rows;
  for (std::int64_t r = 0; r < n; ++r) {
    const auto u = static_cast<std::size_t>(r);
    if (!keep[u]) continue;
    rows.push_back(static_cast<Eigen::Index>(r));
    o.label.push_back(s.label[u]);
    o.trial.push_back(s.trial[u]);
    o.subject.push_back(s.subject[u]);
    o.object.push_back(s.object[u]);
    o.frame_index.push_back(s.frame_index[u]);
    o.touch_frame.push_back(touch[u]);
    o.time_s.push_back(s.time_s[u]);
    if (s.has_images()) o.image.insert(o.image.end(), s.image.begin() + static_cast<std::ptrdiff_t>(u * image_px), s.image.begin() + static_cast<std::ptrdiff_t>((u + 1) * image_px));
    if (s.has_crops()) o.hand_crop.insert(o.hand_crop.end(), s.hand_crop.begin() + static_cast<std::ptrdiff_t>(u * crop_px), s.hand_crop.begin() + static_cast<std::ptrdiff_t>((u + 1) * crop_px));
    if (!s.gaze_valid.empty()) o.gaze_valid.push_back(s.gaze_valid[u]);
  }
  const auto m = static_cast<Eigen::Index>(rows.size());
  auto pick = [&](const auto& src, auto& dst) {
    if (src.rows() == 0) return;
    dst.resize(m, src.cols());
    for (Eigen::Index k = 0; k < m; ++k) dst.row(k) = src.row(rows[static_cast<std::size_t>(k)]);
  };
  pick(s.gaze_rel, o.gaze_rel);
  pick(s.vr_hand, o.vr_hand);
  pick(s.vr_gaze, o.vr_gaze);
  io::ValidateGraspSamples(o);
  return o;
}

}  // namespace handpose::eval
