#include "handpose/gaze/analysis.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <numbers>
#include <optional>

#include <fmt/format.h>
#include <opencv2/imgproc.hpp>

#include "cv_image.hpp"
#include "handpose/core/error.hpp"
#include "handpose/core/logging.hpp"
#include "handpose/core/units.hpp"

namespace handpose::gaze {

namespace {

// The gaze trace in the video clock (Tobii sync points applied; identity otherwise).
GazeTrace VideoClockTrace(const GraspRecording& rec, double min_confidence) {
  GazeTrace t = MakeGazeTrace(rec.gaze, rec.frame_size(), rec.descriptor.camera_hfov_deg, min_confidence);
  if (!rec.gaze.video_sync.empty())
    for (double& x : t.time_s) x = VideoTimeFromDeviceTime(rec.gaze, x);
  return t;
}

std::vector<std::size_t> ByBegin(const io::GraspAnnotationSet& set) {
  std::vector<std::size_t> order(set.items.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::stable_sort(order.begin(), order.end(),
                   [&](std::size_t a, std::size_t b) { return set.items[a].begin < set.items[b].begin; });
  return order;
}

}  // namespace

LeadOnset ParseLeadOnset(std::string_view name) {
  if (name == "dwell") return LeadOnset::kDwell;
  if (name == "fixation") return LeadOnset::kFixation;
  throw ConfigError(fmt::format("gaze lead onset: expected dwell or fixation, got '{}'", name));
}

std::string_view ToString(LeadOnset onset) { return onset == LeadOnset::kDwell ? "dwell" : "fixation"; }

std::vector<GazeLead> MeasureGazeLeads(const GraspRecording& rec, const GazeLeadOptions& o) {
  if (rec.boxes.boxes.empty())
    throw InputError::At(rec.descriptor.path.string(), "boxes", "object boxes (the gaze lead needs the target object)",
                         "none");
  const GazeTrace trace = VideoClockTrace(rec, o.min_confidence);
  const std::vector<Fixation> fixations =
      o.onset == LeadOnset::kFixation ? DetectFixations(trace, o.fixations) : std::vector<Fixation>{};
  const double t0 = rec.video.frame_times_s.front();
  const auto frame = rec.frame_size();
  std::vector<GazeLead> out;
  double prev_end = -std::numeric_limits<double>::infinity();
  for (std::size_t i : ByBegin(rec.annotations)) {
    const auto& a = rec.annotations.items[i];
    const double begin_c = rec.AnnotationToClock(a.begin), end_c = rec.AnnotationToClock(a.end);
    const double window_start = std::max(begin_c - o.lookback_s, prev_end);
    prev_end = end_c;
    if (!a.touch) continue;
    const double touch_c = rec.AnnotationToClock(*a.touch);
    GazeLead lead;
    lead.trial = a.trial;
    lead.grasp = a.grasp_name;
    lead.grasp_id = a.grasp_id;
    lead.annotation_line = a.line;
    lead.object = rec.annotation_objects[i];
    lead.begin_s = begin_c - t0;
    lead.touch_s = touch_c - t0;
    // At the image centre of the pinhole scene camera (fixation.hpp): f tan(margin).
    const double focal_px = 0.5 * frame.width_px / std::tan(0.5 * rec.descriptor.camera_hfov_deg * kRadPerDeg);
    const double margin_px = focal_px * std::tan(o.box_margin_deg * kRadPerDeg);
    const auto on_box = [&](double t, const Eigen::Vector2d& position_norm) {
      const io::ObjectBox* box = rec.BoxNear(rec.NearestFrame(t), lead.object, o.box_hold_frames);
      if (!box) return false;
      const Eigen::Vector2d px = io::NormToPixels(position_norm, frame);
      return px.x() >= box->x_px - margin_px && px.x() <= box->x_px + box->w_px + margin_px &&
             px.y() >= box->y_px - margin_px && px.y() <= box->y_px + box->h_px + margin_px;
    };
    // Walk back from the touch: off-target gaze just before contact is skipped (the eyes may
    // already move on, thesis §6.4); then the dwell runs back while the gaze stays on the
    // box. Searching forward for the first on-target look after the window start instead
    // would pick up the end of an earlier dwell on the same object.
    std::optional<double> opening;
    if (o.onset == LeadOnset::kDwell) {
      auto it = std::upper_bound(trace.time_s.begin(), trace.time_s.end(), touch_c);
      double last_on = 0;
      for (auto i = static_cast<std::size_t>(it - trace.time_s.begin()); i-- > 0;) {
        const double t = trace.time_s[i];
        if (t < window_start) {
          lead.censored = opening.has_value();
          break;
        }
        if (!trace.valid[i]) continue;
        if (on_box(t, trace.position_norm[i])) {
          opening = last_on = t;
        } else if (opening ? last_on - t > o.max_excursion_s : touch_c - t > o.max_touch_gap_s) {
          break;
        }
      }
    } else {
      // The same walk over fixations (centroid on the box); any off-target fixation ends it.
      auto it = std::upper_bound(fixations.begin(), fixations.end(), touch_c,
                                 [](double t, const Fixation& f) { return t < f.start_s; });
      while (it != fixations.begin()) {
        const Fixation& f = *--it;
        if (f.end_s < window_start) break;
        if (on_box(0.5 * (f.start_s + f.end_s), f.centroid_norm)) {
          opening = f.start_s;
          lead.censored = f.start_s < window_start;
        } else if (opening || touch_c - f.end_s > o.max_touch_gap_s) {
          break;
        }
      }
    }
    if (opening) {
      lead.found = true;
      lead.fixation_start_s = *opening - t0;
      lead.lead_s = touch_c - *opening;
    } else {
      lead.censored = false;
    }
    out.push_back(lead);
  }
  return out;
}

std::vector<GraspHeatmap> AccumulateHeatmaps(const std::vector<GraspRecording>& recordings,
                                             const std::vector<std::string>& class_names, const HeatmapOptions& o) {
  if (o.time_steps < 1 || o.tile_width_px < 8 || !(o.sigma_px > 0))
    throw ConfigError(fmt::format("heat maps: expected time_steps >= 1, tile_width_px >= 8, sigma_px > 0, got {}, {}, {}",
                                  o.time_steps, o.tile_width_px, o.sigma_px));
  if (recordings.empty()) throw InputError::At("<heat maps>", "", "at least one recording", "none");
  const int steps = o.time_steps;
  const auto& f0 = recordings.front().video;
  const int W = o.tile_width_px;
  const int H = std::max(1, static_cast<int>(std::lround(static_cast<double>(f0.height_px) * W / f0.width_px)));
  std::vector<GraspHeatmap> maps(class_names.size());
  std::vector<std::vector<std::vector<float>>> frame_sum(class_names.size());
  std::vector<std::vector<int>> frame_count(class_names.size());
  for (std::size_t g = 0; g < maps.size(); ++g) {
    maps[g].grasp = class_names[g];
    maps[g].grasp_id = static_cast<int>(g) + 1;
    maps[g].width_px = W;
    maps[g].height_px = H;
    maps[g].heat.assign(static_cast<std::size_t>(steps), std::vector<float>(static_cast<std::size_t>(W * H), 0.f));
    maps[g].instances_per_step.assign(static_cast<std::size_t>(steps), 0);
    if (o.mean_frames) {
      frame_sum[g].assign(static_cast<std::size_t>(steps), std::vector<float>(static_cast<std::size_t>(W * H * 3), 0.f));
      frame_count[g].assign(static_cast<std::size_t>(steps), 0);
    }
  }
  const int radius = static_cast<int>(std::ceil(3 * o.sigma_px));
  const double norm = 1.0 / (2 * std::numbers::pi * o.sigma_px * o.sigma_px);
  for (const GraspRecording& rec : recordings) {
    const GazeTrace trace = VideoClockTrace(rec, o.min_confidence);
    std::map<std::int64_t, std::vector<std::pair<std::size_t, int>>> wanted_frames;  // frame -> (grasp, step)
    for (const auto& a : rec.annotations.items) {
      const auto g = static_cast<std::size_t>(a.grasp_id - 1);
      if (g >= maps.size()) continue;
      ++maps[g].num_instances;
      const double b = rec.AnnotationToClock(a.begin), e = rec.AnnotationToClock(a.end);
      for (int s = 0; s < steps; ++s) {
        const double lo = b + (e - b) * s / steps, hi = b + (e - b) * (s + 1) / steps;
        if (o.mean_frames) wanted_frames[rec.NearestFrame(0.5 * (lo + hi))].emplace_back(g, s);
        const auto first = std::lower_bound(trace.time_s.begin(), trace.time_s.end(), lo) - trace.time_s.begin();
        const auto last = std::lower_bound(trace.time_s.begin(), trace.time_s.end(), hi) - trace.time_s.begin();
        int count = 0;
        for (auto k = first; k < last; ++k) count += trace.valid[static_cast<std::size_t>(k)];
        if (count == 0) continue;
        ++maps[g].instances_per_step[static_cast<std::size_t>(s)];
        auto& heat = maps[g].heat[static_cast<std::size_t>(s)];
        for (auto k = first; k < last; ++k) {
          if (!trace.valid[static_cast<std::size_t>(k)]) continue;
          const double px = trace.position_norm[static_cast<std::size_t>(k)].x() * W;
          const double py = trace.position_norm[static_cast<std::size_t>(k)].y() * H;
          const int cx = static_cast<int>(std::floor(px)), cy = static_cast<int>(std::floor(py));
          for (int y = std::max(0, cy - radius); y <= std::min(H - 1, cy + radius); ++y)
            for (int x = std::max(0, cx - radius); x <= std::min(W - 1, cx + radius); ++x) {
              const double dx = x + 0.5 - px, dy = y + 0.5 - py;
              heat[static_cast<std::size_t>(y * W + x)] +=
                  static_cast<float>(norm * std::exp(-(dx * dx + dy * dy) / (2 * o.sigma_px * o.sigma_px)) / count);
            }
        }
      }
    }
    if (!o.mean_frames || wanted_frames.empty()) continue;
    VideoReader reader(rec.descriptor.video);
    Image frame;
    while (reader.position() <= wanted_frames.rbegin()->first && reader.Next(&frame)) {
      const auto it = wanted_frames.find(reader.position() - 1);
      if (it == wanted_frames.end()) continue;
      const Image small = Resize(frame, W, H);
      for (const auto& [g, s] : it->second) {
        auto& acc = frame_sum[g][static_cast<std::size_t>(s)];
        for (std::size_t k = 0; k < acc.size(); ++k) acc[k] += small.data[k];
        ++frame_count[g][static_cast<std::size_t>(s)];
      }
    }
  }
  for (std::size_t g = 0; g < maps.size(); ++g) {
    for (int s = 0; s < steps; ++s) {
      const int n = maps[g].instances_per_step[static_cast<std::size_t>(s)];
      if (n > 0)
        for (float& v : maps[g].heat[static_cast<std::size_t>(s)]) v /= static_cast<float>(n);
      if (!o.mean_frames) continue;
      Image im = Image::Zeros(W, H, 3);
      const int c = frame_count[g][static_cast<std::size_t>(s)];
      if (c > 0)
        for (std::size_t k = 0; k < im.data.size(); ++k)
          im.data[k] = static_cast<std::uint8_t>(std::lround(frame_sum[g][static_cast<std::size_t>(s)][k] / c));
      maps[g].mean_frames.push_back(std::move(im));
    }
  }
  return maps;
}

Image RenderHeatmapMosaic(const GraspHeatmap& m, int columns) {
  const int steps = static_cast<int>(m.heat.size());
  if (steps == 0 || columns < 1) throw Error("RenderHeatmapMosaic: empty heat map");
  const int rows = (steps + columns - 1) / columns, pad = 2;
  const int W = m.width_px, H = m.height_px;
  cv::Mat mosaic(rows * (H + pad) + pad, columns * (W + pad) + pad, CV_8UC3, cv::Scalar(255, 255, 255));
  float peak = 0;
  for (const auto& h : m.heat) peak = std::max(peak, *std::max_element(h.begin(), h.end()));
  for (int s = 0; s < steps; ++s) {
    cv::Mat tile(H, W, CV_8UC3);
    const auto& heat = m.heat[static_cast<std::size_t>(s)];
    for (int y = 0; y < H; ++y)
      for (int x = 0; x < W; ++x) {
        double grey = 90;
        if (!m.mean_frames.empty()) {
          const Image& f = m.mean_frames[static_cast<std::size_t>(s)];
          grey = 0.6 * (0.299 * f.at(x, y, 0) + 0.587 * f.at(x, y, 1) + 0.114 * f.at(x, y, 2));
        }
        const double h = peak > 0 ? std::min(1.0, static_cast<double>(heat[static_cast<std::size_t>(y * W + x)] / peak)) : 0.0;
        const double dim = grey * (1 - 0.7 * h);
        tile.at<cv::Vec3b>(y, x) = cv::Vec3b(static_cast<uchar>(dim), static_cast<uchar>(grey + (255 - grey) * h),
                                             static_cast<uchar>(dim));  // BGR: green heat
      }
    cv::putText(tile, std::to_string(s + 1), cv::Point(3, 12), cv::FONT_HERSHEY_PLAIN, 0.8, cv::Scalar(255, 255, 255), 1);
    const int r = s / columns, c = s % columns;
    tile.copyTo(mosaic(cv::Rect(pad + c * (W + pad), pad + r * (H + pad), W, H)));
  }
  return internal::FromMat(mosaic);
}

}  // namespace handpose::gaze
