// Class pruning and grouping of the task experiment (thesis §6.8.2): drop the grasp classes
// with fewer than 75 frames, then merge the remaining grasps into groups found by spectral
// co-clustering of a confusion matrix. A grouping is stored as JSON (handpose.class_grouping:
// group names and the member class names of each group) so every fold process uses the same one.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "handpose/io/grasp_samples.hpp"

namespace handpose::eval {

// Removes the frames of every grasp class with fewer than `min_frames` frames in `samples`
// and renumbers the rest (idle stays 0). `dropped` receives the removed class names.
io::GraspSamples DropRareClasses(const io::GraspSamples& samples, std::int64_t min_frames,
                                 std::vector<std::string>* dropped = nullptr);

struct ClassGrouping {
  std::vector<std::string> group_names;             // "group1", ...
  std::vector<std::vector<std::string>> members;    // class names of each group
};

// Groups the grasp classes 1..C-1 of a C×C confusion matrix (rows true) by co-clustering its
// grasp block into k groups (row labels; Dhillon 2001). Groups are numbered by their smallest
// member class index, so the result does not depend on k-means' cluster numbering.
// InputError when the grasp block is all zero or a grasp class has no row counts. k-means
// may leave a cluster with columns only, so fewer than k groups can come back: callers report it.
// Removes the frames of every grasp class seen in fewer than `min_groups` distinct values of
// `group` (one id per frame: the split's subject / object / trial) and renumbers the rest: a
// class that one held-out group alone performed is missing from that fold's training set.
io::GraspSamples DropClassesOfFewGroups(const io::GraspSamples& samples, const std::vector<std::int32_t>& group, int min_groups,
                                        std::vector<std::string>* dropped);

ClassGrouping GroupClassesByConfusion(const Eigen::MatrixXd& confusion_counts, const std::vector<std::string>& class_names,
                                      int k, std::uint64_t seed = 1);

// Relabels every grasp frame with its group (class names become idle + group names).
// InputError when a grasp class of the samples is in no group or in two.
io::GraspSamples ApplyGrouping(const io::GraspSamples& samples, const ClassGrouping& grouping);

void WriteGrouping(const std::filesystem::path& path, const ClassGrouping& grouping);
ClassGrouping ReadGrouping(const std::filesystem::path& path);

}  // namespace handpose::eval
