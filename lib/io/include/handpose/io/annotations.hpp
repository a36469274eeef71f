// Grasp annotations (trial, grasp type, begin / touching point / end) and
// per-frame object bounding boxes (pixels, top-left origin, y down) for the
// grasp-prediction experiments of thesis ch. 6-7. CSV formats: docs/gaze-formats.md.
#pragma once

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace handpose::io {

// Grasp classes of thesis fig. 6.2, ids 1..5 (0 is non-grasp and is not annotated).
std::vector<std::string> ThesisGraspNames();  // body_normal, body_backhand, neck_normal, top_precision, top_wrapping

enum class AnnotationUnit { kSeconds, kFrames };

struct GraspAnnotation {
  std::string trial;
  int grasp_id = 0;          // 1-based index into the grasp names
  std::string grasp_name;    // canonical name
  double begin = 0;          // in `unit` of the set
  std::optional<double> touch;  // touching point; empty cell = not annotated
  double end = 0;
  // Optional `reject` column: why the experimenter rejected this grasp (thesis §7.1: more
  // than two tries, tracking glitches, a grasp other than the instructed one); empty = kept.
  std::string reject;
  std::size_t line = 0;      // 1-based line in the CSV, for messages
};

struct GraspAnnotationSet {
  std::filesystem::path source;
  AnnotationUnit unit = AnnotationUnit::kSeconds;
  std::vector<std::string> grasp_names;
  std::vector<GraspAnnotation> items;  // in file order
};

struct AnnotationReadOptions {
  std::vector<std::string> grasp_names = ThesisGraspNames();
  // Recording length in the file's unit (seconds, or number of frames); when
  // set every begin/touch/end must lie in [0, length] (frames: [0, length)).
  std::optional<double> recording_length;
};

// CSV with a header naming the unit through the column names:
//   trial,grasp,begin_s,touch_s,end_s        (times in seconds)
//   trial,grasp,begin_frame,touch_frame,end_frame   (frame indices, integers)
// plus optional columns (e.g. object; reject = a reason, empty to keep the grasp).
// `grasp` is a name (case, '-', '_' and ' ' ignored) or a 1-based id. Errors
// (InputError naming file and line): missing column, unknown grasp, bad
// number, begin <= touch <= end violated, outside the recording, or two
// annotations of one trial overlapping.
GraspAnnotationSet ReadGraspAnnotations(const std::filesystem::path& path,
                                        const AnnotationReadOptions& options = {});

struct ObjectBox {
  std::int64_t frame = 0;  // video frame index
  double x_px = 0, y_px = 0;  // upper-left corner
  double w_px = 0, h_px = 0;
  std::string object;      // "" when the file has no object column
};

struct ObjectBoxTrack {
  std::filesystem::path source;
  std::vector<ObjectBox> boxes;  // sorted by (frame, object)
  // The box of `object` in `frame`, or nullptr.
  const ObjectBox* Find(std::int64_t frame, const std::string& object = "") const;
};

struct ObjectBoxReadOptions {
  std::optional<int> frame_width_px, frame_height_px;  // when set, boxes must lie inside (1 px slack)
  std::optional<std::int64_t> num_frames;              // when set, frame must be < num_frames
};

// CSV `frame,x,y,w,h[,object]` (header required). Errors: non-integer or
// negative frame, non-finite or non-positive w/h, box outside the frame,
// the same (frame, object) twice.
ObjectBoxTrack ReadObjectBoxes(const std::filesystem::path& path, const ObjectBoxReadOptions& options = {});

}  // namespace handpose::io
