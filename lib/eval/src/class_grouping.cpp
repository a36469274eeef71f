#include "handpose/eval/class_grouping.hpp"

#include <algorithm>
#include <map>
#include <set>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "handpose/core/atomic_file.hpp"
#include "handpose/core/error.hpp"
#include "handpose/eval/coclustering.hpp"
#include "handpose/io/formats.hpp"
#include "samples_source.hpp"

namespace handpose::eval {
namespace {
using nlohmann::json;
constexpr const char* kGroupingFormat = io::kClassGroupingFormat;

// New label of every old label; rows whose new label is < 0 are dropped.
io::GraspSamples Relabel(const io::GraspSamples& s, const std::vector<int>& new_label, std::vector<std::string> new_names) {
  std::vector<bool> keep(static_cast<std::size_t>(s.size()));
  for (std::int64_t r = 0; r < s.size(); ++r) keep[static_cast<std::size_t>(r)] = new_label[static_cast<std::size_t>(s.label[static_cast<std::size_t>(r)])] >= 0;
  io::GraspSamples out = io::SelectRows(s, keep);
  for (auto& l : out.label) l = new_label[static_cast<std::size_t>(l)];
  out.class_names = std::move(new_names);
  return out;
}
}  // namespace

io::GraspSamples DropRareClasses(const io::GraspSamples& s, std::int64_t min_frames, std::vector<std::string>* dropped) {
  std::vector<std::int64_t> count(static_cast<std::size_t>(s.num_classes()), 0);
  for (const auto l : s.label) ++count[static_cast<std::size_t>(l)];
  std::vector<int> new_label(count.size(), -1);
  std::vector<std::string> names = {s.class_names[0]};
  new_label[0] = 0;
  for (std::size_t c = 1; c < count.size(); ++c) {
    if (count[c] >= min_frames) {
      new_label[c] = static_cast<int>(names.size());
      names.push_back(s.class_names[c]);
    } else if (dropped) {
      dropped->push_back(s.class_names[c]);
    }
  }
  if (names.size() < 2)
    throw InputError::At(SourceOf(s), "/frames/label", fmt::format("a grasp class with at least {} frames", min_frames), "none");
  return Relabel(s, new_label, names);
}

io::GraspSamples DropClassesOfFewGroups(const io::GraspSamples& s, const std::vector<std::int32_t>& group, int min_groups,
                                        std::vector<std::string>* dropped) {
  if (group.size() != s.label.size()) throw Error(fmt::format("DropClassesOfFewGroups: {} group ids for {} frames", group.size(), s.label.size()));
  std::vector<std::set<std::int32_t>> groups(static_cast<std::size_t>(s.num_classes()));
  for (std::size_t r = 0; r < s.label.size(); ++r) groups[static_cast<std::size_t>(s.label[r])].insert(group[r]);
  std::vector<int> new_label(groups.size(), -1);
  std::vector<std::string> names = {s.class_names[0]};
  new_label[0] = 0;
  for (std::size_t c = 1; c < groups.size(); ++c) {
    if (static_cast<int>(groups[c].size()) >= min_groups) {
      new_label[c] = static_cast<int>(names.size());
      names.push_back(s.class_names[c]);
    } else if (dropped) {
      dropped->push_back(s.class_names[c]);
    }
  }
  if (names.size() < 2)
    throw InputError::At(SourceOf(s), "/frames/label", fmt::format("a grasp class in at least {} held-out groups", min_groups), "none");
  return Relabel(s, new_label, names);
}

ClassGrouping GroupClassesByConfusion(const Eigen::MatrixXd& counts, const std::vector<std::string>& names, int k, std::uint64_t seed) {
  const auto c = static_cast<Eigen::Index>(names.size());
  if (counts.rows() != c || counts.cols() != c) throw Error(fmt::format("GroupClassesByConfusion: {} x {} matrix for {} classes", counts.rows(), counts.cols(), c));
  const Eigen::MatrixXd block = counts.bottomRightCorner(c - 1, c - 1);
  // An empty block (a network that never ranks one grasp above another, or no grasp frames)
  // carries no grouping; co-clustering it would return an arbitrary partition.
  if (!(block.sum() > 0))
    throw InputError::At("confusion matrix", "grasp block", "counts of grasp frames among the grasp classes", "all zero");
  for (Eigen::Index i = 0; i < block.rows(); ++i)
    if (!(block.row(i).sum() > 0))
      throw InputError::At("confusion matrix", fmt::format("row of class '{}'", names[static_cast<std::size_t>(i + 1)]),
                           "test frames of every grasp class to be grouped", "none");
  const CoclusterResult r = SpectralCocluster(block, k, seed);
  // Renumber clusters by their first member class.
  std::map<int, int> order;
  for (const int label : r.row_labels)
    if (!order.count(label)) order[label] = static_cast<int>(order.size());
  ClassGrouping g;
  g.members.resize(order.size());
  for (std::size_t i = 0; i < r.row_labels.size(); ++i) g.members[static_cast<std::size_t>(order[r.row_labels[i]])].push_back(names[i + 1]);
  for (std::size_t i = 0; i < g.members.size(); ++i) g.group_names.push_back(fmt::format("group{}", i + 1));
  return g;
}

io::GraspSamples ApplyGrouping(const io::GraspSamples& s, const ClassGrouping& g) {
  std::map<std::string, int> group_of;
  for (std::size_t i = 0; i < g.members.size(); ++i)
    for (const auto& m : g.members[i]) {
      if (group_of.count(m)) throw InputError::At("grouping", "class '" + m + "'", "one group per class", "two groups");
      group_of[m] = static_cast<int>(i) + 1;
    }
  std::vector<int> new_label(static_cast<std::size_t>(s.num_classes()), 0);
  for (int c = 1; c < s.num_classes(); ++c) {
    const auto it = group_of.find(s.class_names[static_cast<std::size_t>(c)]);
    if (it == group_of.end()) throw InputError::At("grouping", "class '" + s.class_names[static_cast<std::size_t>(c)] + "'", "a group for every grasp class of " + SourceOf(s), "none");
    new_label[static_cast<std::size_t>(c)] = it->second;
  }
  std::vector<std::string> names = {s.class_names[0]};
  names.insert(names.end(), g.group_names.begin(), g.group_names.end());
  return Relabel(s, new_label, names);
}

void WriteGrouping(const std::filesystem::path& path, const ClassGrouping& g) {
  json j = {{"format", kGroupingFormat}, {"format_version", io::kClassGroupingVersion}, {"groups", json::array()}};
  for (std::size_t i = 0; i < g.members.size(); ++i) j["groups"].push_back({{"name", g.group_names[i]}, {"members", g.members[i]}});
  WriteFileAtomic(path, j.dump(2) + "\n");
}

ClassGrouping ReadGrouping(const std::filesystem::path& path) {
  ClassGrouping g;
  try {
    const json j = json::parse(ReadFile(path));
    if (j.value("format", "") != kGroupingFormat) throw InputError::At(path.string(), "format", kGroupingFormat, j.value("format", "none"));
    for (const auto& grp : j.at("groups")) {
      g.group_names.push_back(grp.at("name").get<std::string>());
      g.members.push_back(grp.at("members").get<std::vector<std::string>>());
    }
  } catch (const json::exception& e) {
    throw InputError::At(path.string(), "", "a class grouping (groups[{name, members}])", e.what());
  }
  if (g.members.empty()) throw InputError::At(path.string(), "groups", "at least one group", "none");
  return g;
}

}  // namespace handpose::eval
