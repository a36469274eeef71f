#include "handpose/eval/class_grouping.hpp"

#include <algorithm>
#include <map>
#include <set>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "handpose/core/atomic_file.hpp"
#include "handpose/core/error.hpp"
#include "handpose/eval/coclustering.hpp"

namespace handpose::eval {
namespace {
using nlohmann::json;
constexpr const char* kGroupingFormat = "handpose.class_grouping";
std::string SourceOf(const io::GraspSamples& s) { return s.source.empty() ? "<memory>" : s.source; }

// New label of every old label; rows whose new label is < 0 are dropped.
io::GraspSamples Relabel(const io::GraspSamples& s, const std::vector<int>& new_label, std::vector<std::string> new_names) {
  std::vector<bool> keep(static_cast<std::size_t>(s.size()));
  for (std::int64_t r = 0; r < s.size(); ++r) keep[static_cast<std::size_t>(r)] = new_label[static_cast<std::size_t>(s.label[static_cast<std::size_t>(r)])] >= 0;
  io::GraspSamples out = SelectRows(s, keep);
  for (auto& l : out.label) l = new_label[static_cast<std::size_t>(l)];
  out.class_names = std::move(new_names);
  return out;
}
}  // namespace

io::GraspSamples SelectRows(const io::GraspSamples& s, const std::vector<bool>& keep) {
  if (keep.size() != static_cast<std::size_t>(s.size())) throw Error(fmt::format("SelectRows: {} flags for {} rows", keep.size(), s.size()));
  io::GraspSamples o;
  o.class_names = s.class_names;
  o.trial_names = s.trial_names;
  o.subject_names = s.subject_names;
  o.object_names = s.object_names;
  o.image_height = s.image_height;
  o.image_width = s.image_width;
  o.crop_height = s.crop_height;
  o.crop_width = s.crop_width;
  o.provenance = s.provenance;
  o.source = s.source;
  std::vector<Eigen::Index> rows;
  for (std::int64_t r = 0; r < s.size(); ++r)
    if (keep[static_cast<std::size_t>(r)]) rows.push_back(r);
  const std::size_t image_bytes = static_cast<std::size_t>(s.image_height) * static_cast<std::size_t>(s.image_width) * 3;
  const std::size_t crop_bytes = static_cast<std::size_t>(s.crop_height) * static_cast<std::size_t>(s.crop_width) * 3;
  for (const Eigen::Index r : rows) {
    const auto u = static_cast<std::size_t>(r);
    o.label.push_back(s.label[u]);
    o.trial.push_back(s.trial[u]);
    o.subject.push_back(s.subject[u]);
    o.object.push_back(s.object[u]);
    o.frame_index.push_back(s.frame_index[u]);
    o.touch_frame.push_back(s.touch_frame[u]);
    o.time_s.push_back(s.time_s[u]);
    if (s.has_images()) o.image.insert(o.image.end(), s.image.begin() + static_cast<std::ptrdiff_t>(u * image_bytes), s.image.begin() + static_cast<std::ptrdiff_t>((u + 1) * image_bytes));
    if (s.has_crops()) o.hand_crop.insert(o.hand_crop.end(), s.hand_crop.begin() + static_cast<std::ptrdiff_t>(u * crop_bytes), s.hand_crop.begin() + static_cast<std::ptrdiff_t>((u + 1) * crop_bytes));
    if (s.has_gaze()) o.gaze_valid.push_back(s.gaze_valid[u]);
  }
  const auto n = static_cast<Eigen::Index>(rows.size());
  auto take = [&](const auto& m, auto& out) {
    out.resize(n, m.cols());
    for (Eigen::Index i = 0; i < n; ++i) out.row(i) = m.row(rows[static_cast<std::size_t>(i)]);
  };
  if (s.has_gaze()) take(s.gaze_rel, o.gaze_rel);
  if (s.has_vr()) {
    take(s.vr_hand, o.vr_hand);
    take(s.vr_gaze, o.vr_gaze);
  }
  return o;
}

io::GraspSamples ConcatenateSamples(const std::vector<io::GraspSamples>& parts) {
  if (parts.empty()) throw Error("ConcatenateSamples: no sample sets");
  if (parts.size() == 1) return parts.front();
  io::GraspSamples o;
  o.class_names = parts.front().class_names;
  o.source = parts.front().source;
  o.provenance = parts.front().provenance;
  auto intern = [](std::vector<std::string>& names, const std::string& n) {
    const auto it = std::find(names.begin(), names.end(), n);
    if (it != names.end()) return static_cast<std::int32_t>(it - names.begin());
    names.push_back(n);
    return static_cast<std::int32_t>(names.size() - 1);
  };
  bool images = true, crops = true, gaze = true, vr = true;
  for (const auto& p : parts) {
    images = images && p.has_images() && p.image_height == parts.front().image_height && p.image_width == parts.front().image_width;
    crops = crops && p.has_crops() && p.crop_height == parts.front().crop_height && p.crop_width == parts.front().crop_width;
    gaze = gaze && p.has_gaze();
    vr = vr && p.has_vr();
  }
  Eigen::Index rows = 0;
  for (const auto& p : parts) rows += p.size();
  if (gaze) o.gaze_rel.resize(rows, 2);
  if (vr) {
    o.vr_hand.resize(rows, parts.front().vr_hand.cols());
    o.vr_gaze.resize(rows, parts.front().vr_gaze.cols());
  }
  if (images) {
    o.image_height = parts.front().image_height;
    o.image_width = parts.front().image_width;
  }
  if (crops) {
    o.crop_height = parts.front().crop_height;
    o.crop_width = parts.front().crop_width;
  }
  Eigen::Index r0 = 0;
  for (const auto& p : parts) {
    const std::string src = p.source.empty() ? "<memory>" : p.source;
    if (p.class_names != o.class_names)
      throw InputError::At(src, "/classes/names", "the class names of " + (o.source.empty() ? std::string("<memory>") : o.source), "others");
    std::vector<std::int32_t> trial_map, subject_map, object_map;
    for (const auto& t : p.trial_names) {
      if (std::find(o.trial_names.begin(), o.trial_names.end(), t) != o.trial_names.end())
        throw InputError::At(src, "/trials/names", "trial names distinct from the other sample files", "'" + t + "' again");
      trial_map.push_back(intern(o.trial_names, t));
    }
    for (const auto& t : p.subject_names) subject_map.push_back(intern(o.subject_names, t));
    for (const auto& t : p.object_names) object_map.push_back(intern(o.object_names, t));
    for (std::int64_t r = 0; r < p.size(); ++r) {
      const auto u = static_cast<std::size_t>(r);
      o.label.push_back(p.label[u]);
      o.trial.push_back(trial_map[static_cast<std::size_t>(p.trial[u])]);
      o.subject.push_back(subject_map[static_cast<std::size_t>(p.subject[u])]);
      o.object.push_back(object_map[static_cast<std::size_t>(p.object[u])]);
      o.frame_index.push_back(p.frame_index[u]);
      o.touch_frame.push_back(p.touch_frame[u]);
      o.time_s.push_back(p.time_s[u]);
    }
    if (images) o.image.insert(o.image.end(), p.image.begin(), p.image.end());
    if (crops) o.hand_crop.insert(o.hand_crop.end(), p.hand_crop.begin(), p.hand_crop.end());
    if (gaze) {
      o.gaze_rel.middleRows(r0, p.size()) = p.gaze_rel;
      o.gaze_valid.insert(o.gaze_valid.end(), p.gaze_valid.begin(), p.gaze_valid.end());
    }
    if (vr) {
      o.vr_hand.middleRows(r0, p.size()) = p.vr_hand;
      o.vr_gaze.middleRows(r0, p.size()) = p.vr_gaze;
    }
    r0 += p.size();
  }
  io::ValidateGraspSamples(o);
  return o;
}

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
  json j = {{"format", kGroupingFormat}, {"format_version", 1}, {"groups", json::array()}};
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
