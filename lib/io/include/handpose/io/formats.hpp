// The registry of handpose's file kinds: every `format` name a handpose file carries (the
// HDF5 root attribute, or the "format" key of a JSON/TOML file) and its current
// `format_version`, defined here and nowhere else, so that a writer and a reader of one
// kind cannot disagree (the ctest architecture/module_graph checks that no other source
// spells a format name). Layouts: docs/data-format.md.
#pragma once

namespace handpose::io {

// HDF5 files.
inline constexpr const char* kSessionFormat = "handpose.session";  // handpose-sync; read by fit, crossval
inline constexpr int kSessionFormatVersion = 1;
inline constexpr const char* kEstimationModelFormat = "handpose.estimation_model";  // handpose-fit
inline constexpr int kEstimationModelFormatVersion = 1;
inline constexpr const char* kGraspSamplesFormat = "handpose.grasp_samples";  // handpose-analyze prepare
inline constexpr int kGraspSamplesVersion = 1;
inline constexpr const char* kFeatureCacheFormat = "handpose.feature_cache";  // image networks' backbone features
inline constexpr const char* kFoldPredictionsFormat = "handpose.fold_predictions";  // one cross-validation fold
inline constexpr int kFoldPredictionsVersion = 1;
inline constexpr const char* kSynthTruthFormat = "handpose.synth_truth";  // handpose-synth estimation
inline constexpr int kSynthTruthFormatVersion = 1;
inline constexpr const char* kSynthGraspTruthFormat = "handpose.synth_grasp_truth";  // handpose-synth grasp
inline constexpr int kSynthGraspTruthFormatVersion = 1;
inline constexpr const char* kGazeHeatmapsFormat = "handpose.gaze_heatmaps";  // handpose-analyze heatmaps
inline constexpr int kGazeHeatmapsVersion = 1;

// JSON files.
inline constexpr const char* kGraspModelFormat = "handpose.grasp_model";  // handpose-train's model.json
inline constexpr int kGraspModelVersion = 1;
inline constexpr const char* kFoldsFormat = "handpose.folds";  // a grasp fold plan
inline constexpr int kFoldsVersion = 1;
inline constexpr const char* kClassGroupingFormat = "handpose.class_grouping";
inline constexpr int kClassGroupingVersion = 1;
inline constexpr const char* kGraspResultsFormat = "handpose.grasp_results";  // a grasp report's results.json
inline constexpr int kGraspResultsVersion = 1;
inline constexpr const char* kRunRecordFormat = "handpose.crossval_run";  // a cross-validation's run.json
inline constexpr int kRunRecordVersion = 1;
inline constexpr const char* kEstimationFoldsFormat = "handpose.estimation_folds";
inline constexpr int kEstimationFoldsVersion = 1;
inline constexpr const char* kEstimationFoldFormat = "handpose.estimation_fold";
inline constexpr int kEstimationFoldVersion = 1;

// TOML recording descriptors written by handpose-synth grasp, read by lib/gaze.
inline constexpr const char* kGraspRecordingFormat = "handpose.grasp_recording";
inline constexpr const char* kVrGraspRecordingFormat = "handpose.vr_grasp_recording";

}  // namespace handpose::io
