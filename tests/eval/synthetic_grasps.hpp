// Small grasp data sets for the eval tests: one trial per (subject, object), each a sequence
// idle, grasp, idle, grasp, ... with every class `repeats` times; gaze near a class-dependent
// spot from a few frames before the grasp (plus noise), a touching point inside every grasp.
// Labels reach the features only through that gaze spot.
#pragma once

#include <cmath>
#include <string>

#include <fmt/format.h>

#include "handpose/core/rng.hpp"
#include "handpose/io/grasp_samples.hpp"

namespace handpose::testing {

struct SyntheticGraspOptions {
  int subjects = 3, objects = 2, classes = 3, repeats = 2;
  int idle_frames = 8, grasp_frames = 12, touch_offset = 6;  // touch = grasp begin + offset
  double fps = 24;
  double gaze_noise_px = 4;
  std::uint64_t seed = 3;
};

inline io::GraspSamples SyntheticGrasps(const SyntheticGraspOptions& o = {}) {
  io::GraspSamples s;
  s.class_names.push_back("idle");
  for (int k = 1; k <= o.classes; ++k) s.class_names.push_back("grasp" + std::to_string(k));
  for (int k = 0; k < o.subjects; ++k) s.subject_names.push_back("s" + std::to_string(k + 1));
  for (int k = 0; k < o.objects; ++k) s.object_names.push_back("o" + std::to_string(k + 1));
  Rng rng(o.seed);
  std::vector<float> gx, gy;
  for (int subj = 0; subj < o.subjects; ++subj)
    for (int obj = 0; obj < o.objects; ++obj) {
      const auto trial = static_cast<std::int32_t>(s.trial_names.size());
      // fmt rather than "s" + std::to_string(...) + ...: GCC 12 -O3 reports a false
      // -Warray-bounds in that concatenation once the test PCH is in (GCC PR 105651 family).
      s.trial_names.push_back(fmt::format("s{}-o{}", subj + 1, obj + 1));
      int f = 0;
      for (int rep = 0; rep < o.repeats; ++rep)
        for (int k0 = 0; k0 < o.classes; ++k0) {
          const int k = 1 + (k0 + rep + subj) % o.classes;  // vary the order
          const int begin = f + o.idle_frames;
          for (int i = 0; i < o.idle_frames + o.grasp_frames; ++i, ++f) {
            const bool grasp = f >= begin;
            const bool gaze_on = f >= begin - 2;
            s.label.push_back(grasp ? k : 0);
            s.trial.push_back(trial);
            s.subject.push_back(subj);
            s.object.push_back(obj);
            s.frame_index.push_back(f);
            s.touch_frame.push_back(grasp ? begin + o.touch_offset : -1);
            s.time_s.push_back(f / o.fps);
            const double angle = 2.0 * M_PI * k / o.classes;
            gx.push_back(static_cast<float>((gaze_on ? 50 + 30 * std::cos(angle) : 50) + rng.Normal(0, o.gaze_noise_px)));
            gy.push_back(static_cast<float>((gaze_on ? 50 + 30 * std::sin(angle) : 110) + rng.Normal(0, o.gaze_noise_px)));
          }
        }
      // Trailing idle so the last grasp ends before the trial does.
      for (int i = 0; i < o.idle_frames; ++i, ++f) {
        s.label.push_back(0);
        s.trial.push_back(trial);
        s.subject.push_back(subj);
        s.object.push_back(obj);
        s.frame_index.push_back(f);
        s.touch_frame.push_back(-1);
        s.time_s.push_back(f / o.fps);
        gx.push_back(static_cast<float>(50 + rng.Normal(0, o.gaze_noise_px)));
        gy.push_back(static_cast<float>(110 + rng.Normal(0, o.gaze_noise_px)));
      }
    }
  const auto n = static_cast<Eigen::Index>(s.label.size());
  s.gaze_rel.resize(n, 2);
  for (Eigen::Index i = 0; i < n; ++i) {
    s.gaze_rel(i, 0) = gx[static_cast<std::size_t>(i)];
    s.gaze_rel(i, 1) = gy[static_cast<std::size_t>(i)];
  }
  s.gaze_valid.assign(static_cast<std::size_t>(n), 1);
  return s;
}

}  // namespace handpose::testing
