#include "handpose/gaze/gaze_preprocess.hpp"

#include <fmt/format.h>

#include <cmath>

#include "handpose/core/error.hpp"

namespace handpose::gaze {

namespace {

bool Usable(const io::GazeSample& s, double min_confidence) {
  return s.valid && s.confidence >= min_confidence && std::isfinite(s.position_norm.x()) &&
         std::isfinite(s.position_norm.y());
}

}  // namespace

io::GazeRecording DropLowConfidence(const io::GazeRecording& recording, double min_confidence) {
  io::GazeRecording out = recording;
  out.samples.clear();
  for (const auto& s : recording.samples) {
    if (Usable(s, min_confidence)) out.samples.push_back(s);
  }
  out.repair_log.push_back(fmt::format("{} of {} samples dropped (invalid or confidence < {})",
                                       recording.samples.size() - out.samples.size(), recording.samples.size(),
                                       min_confidence));
  return out;
}

std::vector<double> UniformFrameTimes(double first_frame_s, double fps, std::size_t num_frames) {
  if (!(fps > 0) || !std::isfinite(first_frame_s)) {
    throw InputError::At("frame times", "", "a positive frame rate and a finite start", fmt::format("{} fps", fps));
  }
  std::vector<double> t(num_frames);
  for (std::size_t k = 0; k < num_frames; ++k) t[k] = first_frame_s + static_cast<double>(k) / fps;
  return t;
}

std::vector<FrameGaze> ResampleToFrames(const io::GazeRecording& recording, const std::vector<double>& frames,
                                        const FrameResampleOptions& options) {
  const std::string name = recording.source.string() + " (frame times)";
  if (frames.size() < 2) {
    throw InputError::At(name, "", "at least two frame times", fmt::format("{}", frames.size()));
  }
  for (std::size_t k = 0; k < frames.size(); ++k) {
    if (!std::isfinite(frames[k]) || (k > 0 && frames[k] <= frames[k - 1])) {
      throw InputError::At(name, fmt::format("frame {}", k), "finite, strictly increasing frame times",
                           fmt::format("{} after {}", frames[k], k > 0 ? frames[k - 1] : 0.0));
    }
  }
  const std::size_t n = frames.size();
  // Interval of frame k: [lo_k, hi_k), the times nearer to frame k than to its neighbours.
  const auto lo = [&](std::size_t k) {
    return k == 0 ? frames[0] - 0.5 * (frames[1] - frames[0]) : 0.5 * (frames[k - 1] + frames[k]);
  };
  const auto hi = [&](std::size_t k) {
    return k + 1 == n ? frames[k] + 0.5 * (frames[k] - frames[k - 1]) : 0.5 * (frames[k] + frames[k + 1]);
  };
  const auto& s = recording.samples;
  std::vector<FrameGaze> out(n);
  std::size_t i = 0;  // first sample not before lo(k)
  for (std::size_t k = 0; k < n; ++k) {
    FrameGaze& f = out[k];
    f.time_s = frames[k];
    const double a = lo(k), b = hi(k);
    while (i < s.size() && s[i].time_s < a) ++i;
    if (options.method == FrameResampling::kIntervalMean) {
      Eigen::Vector2d sum = Eigen::Vector2d::Zero();
      for (std::size_t j = i; j < s.size() && s[j].time_s < b; ++j) {
        if (!Usable(s[j], options.min_confidence)) continue;
        sum += s[j].position_norm;
        ++f.num_samples;
      }
      if (f.num_samples > 0) {
        f.position_norm = sum / static_cast<double>(f.num_samples);
        f.missing = false;
      }
    } else {
      const double ga = options.max_gap_s > 0 ? frames[k] - options.max_gap_s : a;
      const double gb = options.max_gap_s > 0 ? frames[k] + options.max_gap_s : b;
      // Binary search for the window, since a user gap may exceed the interval.
      auto first = std::lower_bound(s.begin(), s.end(), ga,
                                    [](const io::GazeSample& g, double t) { return g.time_s < t; });
      double best = std::numeric_limits<double>::infinity();
      for (auto it = first; it != s.end() && (options.max_gap_s > 0 ? it->time_s <= gb : it->time_s < gb); ++it) {
        if (!Usable(*it, options.min_confidence)) continue;
        const double d = std::abs(it->time_s - frames[k]);
        if (d < best) {
          best = d;
          f.position_norm = it->position_norm;
          f.missing = false;
          f.num_samples = 1;
        }
      }
    }
  }
  return out;
}

Eigen::Vector2d GazeRelativeToBox(const Eigen::Vector2d& gaze_norm, const io::ObjectBox& box, const io::FrameSize& frame,
                                  bool normalise_by_box_size) {
  const Eigen::Vector2d px = NormToPixels(gaze_norm, frame);
  Eigen::Vector2d rel(px.x() - box.x_px, px.y() - box.y_px);
  if (normalise_by_box_size) rel = Eigen::Vector2d(rel.x() / box.w_px, rel.y() / box.h_px);
  return rel;
}

std::vector<RelativeGaze> GazeRelativeToBoxes(const std::vector<FrameGaze>& per_frame, std::int64_t first_frame,
                                              const io::ObjectBoxTrack& boxes, const io::FrameSize& frame,
                                              const BoxRelativeOptions& options) {
  std::vector<RelativeGaze> out(per_frame.size());
  const io::ObjectBox* last = nullptr;
  std::int64_t last_frame = 0;
  for (std::size_t k = 0; k < per_frame.size(); ++k) {
    const std::int64_t f = first_frame + static_cast<std::int64_t>(k);
    const io::ObjectBox* box = boxes.Find(f, options.object);
    bool held = false;
    if (box) {
      last = box;
      last_frame = f;
    } else if (last && f - last_frame <= static_cast<std::int64_t>(options.max_hold_frames)) {
      box = last;
      held = true;
    }
    if (!box || per_frame[k].missing) continue;
    out[k].position = GazeRelativeToBox(per_frame[k].position_norm, *box, frame, options.normalise_by_box_size);
    out[k].missing = false;
    out[k].box_held = held;
  }
  return out;
}

std::vector<FrameWindow> SlidingWindows(std::size_t num_frames, const WindowOptions& options) {
  if (options.length == 0) throw InputError::At("window options", "length", "a positive window length", "0");
  std::vector<FrameWindow> out;
  const std::size_t start = options.allow_partial ? 0 : options.length - 1;
  for (std::size_t t = start; t < num_frames; ++t) {
    FrameWindow w;
    w.target = t;
    w.end = t + 1;
    w.begin = w.end >= options.length ? w.end - options.length : 0;
    out.push_back(w);
  }
  return out;
}

std::size_t CountMissing(const FrameWindow& window, const std::vector<FrameGaze>& per_frame) {
  std::size_t missing = 0;
  for (std::size_t k = window.begin; k < window.end && k < per_frame.size(); ++k) missing += per_frame[k].missing;
  return missing;
}

}  // namespace handpose::gaze
