// One cross-validation fold's results on disk, so that folds can run as separate processes
// (--fold K, SLURM arrays), be skipped when finished and be merged later. A fold folder holds
// test_samples.h5 (the fold's test frames without images, handpose.grasp_samples),
// predictions.h5 (handpose.fold_predictions: one N×C likelihood matrix per network),
// fold.json (name, index, networks, per-network training info) and, written last, DONE.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include "handpose/io/grasp_samples.hpp"
#include "handpose/io/formats.hpp"

namespace handpose::eval {

using io::kFoldPredictionsFormat;
using io::kFoldPredictionsVersion;
inline constexpr const char* kFoldDoneMarker = "DONE";

struct FoldOutput {
  std::string name;   // the held-out group
  int index = 0;      // position in the fold plan
  io::GraspSamples test;  // test frames (images dropped)
  std::vector<std::string> networks;
  std::vector<Eigen::MatrixXf> likelihoods;  // per network, test.size() × classes
  nlohmann::json info = nlohmann::json::object();  // training summaries, timings
};

// Writes the files (each atomically), then the DONE marker. Checks shapes first (InputError).
void WriteFoldOutput(const std::filesystem::path& dir, const FoldOutput& fold);
// True when DIR/DONE exists: the fold finished and its files are complete.
bool FoldComplete(const std::filesystem::path& dir);
// InputError naming the folder when DONE is missing or a file is inconsistent.
FoldOutput ReadFoldOutput(const std::filesystem::path& dir);

// The test frames of `samples` without images (what a fold folder keeps).
io::GraspSamples WithoutImages(io::GraspSamples samples);

}  // namespace handpose::eval
