// Gaze analyses of thesis ch. 5-6: the gaze lead (first fixation on the target
// object -> touching point, §5.1, mean 0.726 s there) and the average gaze heat
// maps per grasp over 48 normalised time steps (§6.4, figs. 6.4-6.8).
// Times in seconds of video time (0 = first frame) unless named *_clock_s.
#pragma once

#include <cstddef>
#include <cstdint>
#include <limits>
#include <string>
#include <string_view>
#include <vector>

#include "handpose/gaze/fixation.hpp"
#include "handpose/gaze/image.hpp"
#include "handpose/gaze/recording.hpp"

namespace handpose::gaze {

// Where the final approach's look at the target begins:
// kDwell: the first usable gaze sample of the final dwell on the target's box (area-of-
//   interest entry), tolerating out-of-box excursions up to max_excursion_s (noise, a
//   blink's edges); robust to the scene camera turning with the head while the eyes hold
//   the object, which stretches a fixation in image coordinates past I-DT/I-VT thresholds.
// kFixation: the start of the first fixation (I-DT or I-VT) of the final run of on-target
//   fixations; detection delays it whenever head motion splits or shortens fixations.
enum class LeadOnset { kDwell, kFixation };
LeadOnset ParseLeadOnset(std::string_view name);  // "dwell" | "fixation"; throws ConfigError
std::string_view ToString(LeadOnset onset);

struct GazeLeadOptions {
  LeadOnset onset = LeadOnset::kDwell;
  FixationOptions fixations;     // kFixation only
  double min_confidence = 0.6;
  // Gaze this close outside the box still counts as on the target: eye-tracker accuracy
  // (0.5-1 deg) plus looks just above a bottle's top for top grasps (thesis fig. 6.7).
  double box_margin_deg = 2.0;
  double max_excursion_s = 0.1;  // kDwell: longer out-of-box runs end the dwell
  // The lead is measured to the first fixation of the final dwell on the target: the run of
  // consecutive on-target fixations that ends at the touching point. The run may reach back
  // to begin - lookback_s, but never before the previous grasp of the recording ended
  // (reaching that bound marks the lead censored).
  double lookback_s = 2.0;
  // Off-target fixations that end within this time before the touch are skipped (the eyes
  // may already leave the object at contact, thesis §6.4); later ones end the search.
  double max_touch_gap_s = 0.5;
  std::int64_t box_hold_frames = 12;  // use a box up to this many frames away when one is missing
};

struct GazeLead {
  std::string trial, grasp;
  int grasp_id = 0;
  std::size_t annotation_line = 0;
  std::string object;
  double begin_s = 0, touch_s = 0;  // video time
  double fixation_start_s = std::numeric_limits<double>::quiet_NaN();
  double lead_s = std::numeric_limits<double>::quiet_NaN();  // touch - fixation start
  bool found = false;
  bool censored = false;  // the fixation began before the search window (lead is a lower bound)
};

// One entry per annotated grasp with a touching point (grasps without one are skipped).
std::vector<GazeLead> MeasureGazeLeads(const GraspRecording& recording, const GazeLeadOptions& options = {});

struct HeatmapOptions {
  int time_steps = 48;
  int tile_width_px = 160;   // heat-map resolution (height from the video's aspect ratio)
  double sigma_px = 6;       // Gaussian splat per gaze sample, at tile resolution
  double min_confidence = 0.6;
  bool mean_frames = true;   // also average the video frames per step (the thesis' background)
};

struct GraspHeatmap {
  std::string grasp;
  int grasp_id = 0;
  int num_instances = 0;
  int width_px = 0, height_px = 0;
  // Per step: mean over instances of each instance's gaze density (samples of
  // that step, each a unit-mass Gaussian divided by the sample count), row-major.
  std::vector<std::vector<float>> heat;
  std::vector<int> instances_per_step;  // instances with a usable sample in the step
  std::vector<Image> mean_frames;       // per step, RGB at tile size (empty without)
};

// Grasp g of every recording contributes one instance; step s of an instance
// covers [begin + s (end - begin) / S, begin + (s + 1) (end - begin) / S).
// Recordings of different frame sizes share the normalised image coordinates.
std::vector<GraspHeatmap> AccumulateHeatmaps(const std::vector<GraspRecording>& recordings,
                                             const std::vector<std::string>& class_names,
                                             const HeatmapOptions& options = {});

// The steps as a mosaic (`columns` tiles a row, step 0 top-left): the mean
// frame darkened to grey with the heat in green, as in figs. 6.4-6.8.
Image RenderHeatmapMosaic(const GraspHeatmap& heatmap, int columns = 8);

}  // namespace handpose::gaze
