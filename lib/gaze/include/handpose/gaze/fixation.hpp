// Fixation detection on a gaze trace (Salvucci & Goldberg 2000): I-VT (velocity
// threshold) and I-DT (dispersion threshold). Positions in degrees of visual
// angle in the scene camera (pinhole model), times in seconds; fixation sample
// ranges are half-open [begin, end) indices into the trace.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string_view>
#include <vector>

#include <Eigen/Core>

#include "handpose/eyetracking/gaze.hpp"

namespace handpose::gaze {

struct GazeTrace {
  std::vector<double> time_s;                  // strictly increasing
  std::vector<Eigen::Vector2d> position_deg;   // horizontal, vertical angle from the optical axis (y down)
  std::vector<Eigen::Vector2d> position_norm;  // canonical normalised image coordinates (io/gaze.hpp)
  std::vector<std::uint8_t> valid;             // 1 = usable sample

  std::size_t size() const { return time_s.size(); }
};

// Normalised image position -> angles for a pinhole scene camera with the given
// horizontal field of view and square pixels: focal length f = (W/2)/tan(hfov/2),
// x_deg = atan((u W - W/2) / f), y_deg = atan((v H - H/2) / f).
Eigen::Vector2d NormToDegrees(const Eigen::Vector2d& position_norm, const io::FrameSize& frame, double hfov_deg);

// Every sample of the recording; `valid` = the device's flag, a finite position
// and confidence >= min_confidence. Equal timestamps: later duplicates are
// marked invalid (a velocity needs dt > 0).
GazeTrace MakeGazeTrace(const io::GazeRecording& recording, const io::FrameSize& frame, double hfov_deg,
                        double min_confidence);

struct Fixation {
  std::size_t begin = 0, end = 0;        // samples [begin, end)
  double start_s = 0, end_s = 0;         // time of the first and of the last sample
  Eigen::Vector2d centroid_deg = Eigen::Vector2d::Zero();
  Eigen::Vector2d centroid_norm = Eigen::Vector2d::Zero();
  double duration_s() const { return end_s - start_s; }
};

// I-VT. The velocity of sample i is |p_i - p_{i-1}| / (t_i - t_{i-1}) (backward
// difference; the first sample of a run of linked valid samples takes its
// successor's). Two samples are linked when both are valid and t_i - t_{i-1} <=
// max_gap_s. Samples below the threshold are fixation samples; maximal runs of
// linked fixation samples lasting >= min_duration_s (last - first sample time)
// are fixations.
struct IvtOptions {
  double velocity_threshold_deg_s = 30;
  double min_duration_s = 0.1;
  double max_gap_s = 0.075;
};
std::vector<Fixation> DetectFixationsIvt(const GazeTrace& trace, const IvtOptions& options = {});

// I-DT. Dispersion D = (max x - min x) + (max y - min y) over a window of linked
// samples. From the first unused sample, the smallest window lasting >=
// min_duration_s is tested; if D <= threshold it grows sample by sample while D
// stays <= threshold and becomes a fixation (its samples are consumed);
// otherwise the window start advances by one sample.
struct IdtOptions {
  double dispersion_threshold_deg = 1.5;
  double min_duration_s = 0.1;
  double max_gap_s = 0.075;
};
std::vector<Fixation> DetectFixationsIdt(const GazeTrace& trace, const IdtOptions& options = {});

enum class FixationMethod { kIvt, kIdt };
FixationMethod ParseFixationMethod(std::string_view name);  // "ivt" | "idt"; ConfigError otherwise
std::string_view ToString(FixationMethod method);

struct FixationOptions {
  FixationMethod method = FixationMethod::kIdt;
  IvtOptions ivt;
  IdtOptions idt;
};
std::vector<Fixation> DetectFixations(const GazeTrace& trace, const FixationOptions& options);

// Per-sample fixation index (-1 = not in a fixation).
std::vector<int> FixationLabels(std::size_t num_samples, const std::vector<Fixation>& fixations);

}  // namespace handpose::gaze
