#include "handpose/io/grasp_samples.hpp"

#include <algorithm>
#include <cmath>
#include <unordered_set>

#include <fmt/format.h>

#include "handpose/core/error.hpp"
#include "handpose/io/h5_file.hpp"

namespace handpose::io {
namespace fs = std::filesystem;

namespace {

std::string Src(const GraspSamples& s) { return s.source.empty() ? "<memory>" : s.source; }

void CheckLength(const GraspSamples& s, const std::string& name, std::size_t got, std::size_t n) {
  if (got != n)
    throw InputError::At(Src(s), name, fmt::format("{} values (one per frame)", n),
                         std::to_string(got));
}

void CheckIndex(const GraspSamples& s, const std::string& name, const std::vector<std::int32_t>& v,
                std::size_t table_size, const std::string& table) {
  for (std::size_t i = 0; i < v.size(); ++i)
    if (v[i] < 0 || static_cast<std::size_t>(v[i]) >= table_size)
      throw InputError::At(Src(s), fmt::format("{} row {}", name, i),
                           fmt::format("an index into {} (0..{})", table,
                                       static_cast<std::int64_t>(table_size) - 1),
                           std::to_string(v[i]));
}

template <typename M>
void CheckMatrix(const GraspSamples& s, const std::string& name, const M& m, std::int64_t n,
                 Eigen::Index cols, const std::vector<std::uint8_t>* valid) {
  if (m.rows() == 0) return;
  if (m.rows() != n || m.cols() != cols)
    throw InputError::At(Src(s), name, fmt::format("{}x{}", n, cols),
                         fmt::format("{}x{}", m.rows(), m.cols()));
  for (Eigen::Index r = 0; r < m.rows(); ++r) {
    if (valid != nullptr && (*valid)[static_cast<std::size_t>(r)] == 0) continue;
    for (Eigen::Index c = 0; c < cols; ++c)
      if (!std::isfinite(m(r, c)))
        throw InputError::At(Src(s), fmt::format("{} row {}", name, r),
                             valid ? "finite values where valid = 1" : "finite values",
                             fmt::format("{}", m(r, c)));
  }
}

void CheckImages(const GraspSamples& s, const std::string& name, const std::vector<std::uint8_t>& v,
                 int h, int w) {
  if (v.empty()) return;
  const auto expected = static_cast<std::size_t>(s.size()) * static_cast<std::size_t>(h) *
                        static_cast<std::size_t>(w) * 3;
  if (h <= 0 || w <= 0 || v.size() != expected)
    throw InputError::At(Src(s), name, fmt::format("{}x{}x{}x3 bytes", s.size(), h, w),
                         fmt::format("{} bytes", v.size()));
}

using RowMatrixF = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

void WriteRowMatrix(H5Writer& w, const std::string& name, const RowMatrixF& m,
                    const std::string& units) {
  w.WriteArray<float>(name, m.data(),
                      {static_cast<hsize_t>(m.rows()), static_cast<hsize_t>(m.cols())}, units);
}

RowMatrixF ReadRowMatrix(const H5Reader& r, const std::string& name, std::int64_t n, int cols,
                         const std::string& units) {
  const auto a = r.ReadArray<float>(name, {n, cols}, units);
  RowMatrixF m(n, cols);
  std::copy(a.data.begin(), a.data.end(), m.data());
  return m;
}

}  // namespace

void ValidateGraspSamples(const GraspSamples& s) {
  const auto n = static_cast<std::size_t>(s.size());
  if (s.class_names.size() < 2)
    throw InputError::At(Src(s), "/classes/names", "idle plus at least one grasp class",
                         fmt::format("{} class names", s.class_names.size()));
  CheckLength(s, "/frames/trial", s.trial.size(), n);
  CheckLength(s, "/frames/subject", s.subject.size(), n);
  CheckLength(s, "/frames/object", s.object.size(), n);
  CheckLength(s, "/frames/frame_index", s.frame_index.size(), n);
  CheckLength(s, "/frames/touch_frame", s.touch_frame.size(), n);
  CheckLength(s, "/frames/time_s", s.time_s.size(), n);
  CheckIndex(s, "/frames/label", s.label, s.class_names.size(), "/classes/names");
  CheckIndex(s, "/frames/trial", s.trial, s.trial_names.size(), "/trials/names");
  CheckIndex(s, "/frames/subject", s.subject, s.subject_names.size(), "/subjects/names");
  CheckIndex(s, "/frames/object", s.object, s.object_names.size(), "/objects/names");
  CheckImages(s, "/frames/image", s.image, s.image_height, s.image_width);
  CheckImages(s, "/frames/hand_crop", s.hand_crop, s.crop_height, s.crop_width);
  if (s.has_gaze()) CheckLength(s, "/frames/gaze_valid", s.gaze_valid.size(), n);
  CheckMatrix(s, "/frames/gaze_rel", s.gaze_rel, s.size(), 2, &s.gaze_valid);
  CheckMatrix(s, "/frames/vr_hand", s.vr_hand, s.size(), kVrHandDims, nullptr);
  CheckMatrix(s, "/frames/vr_gaze", s.vr_gaze, s.size(), 3, nullptr);
  if ((s.vr_hand.rows() == 0) != (s.vr_gaze.rows() == 0))
    throw InputError::At(Src(s), "/frames/vr_hand, /frames/vr_gaze", "both or neither",
                         "only one of them");
  std::unordered_set<std::int32_t> seen;
  for (std::size_t i = 0; i < n; ++i) {
    if (!std::isfinite(s.time_s[i]))
      throw InputError::At(Src(s), fmt::format("/frames/time_s row {}", i), "a finite time",
                           fmt::format("{}", s.time_s[i]));
    if (i > 0 && s.trial[i] == s.trial[i - 1]) {
      if (s.frame_index[i] <= s.frame_index[i - 1])
        throw InputError::At(Src(s), fmt::format("/frames/frame_index row {}", i),
                             fmt::format("> {} (frames of a trial in increasing order)",
                                         s.frame_index[i - 1]),
                             std::to_string(s.frame_index[i]));
      if (s.time_s[i] < s.time_s[i - 1])
        throw InputError::At(Src(s), fmt::format("/frames/time_s row {}", i),
                             fmt::format(">= {} s (time going forward within trial '{}')",
                                         s.time_s[i - 1], s.trial_names[s.trial[i]]),
                             fmt::format("{} s", s.time_s[i]));
      if (s.subject[i] != s.subject[i - 1])
        throw InputError::At(Src(s), fmt::format("/frames/subject row {}", i),
                             fmt::format("one subject per trial ('{}')",
                                         s.subject_names[s.subject[i - 1]]),
                             s.subject_names[s.subject[i]]);
    } else if (!seen.insert(s.trial[i]).second) {
      throw InputError::At(Src(s), fmt::format("/frames/trial row {}", i),
                           "the rows of a trial to be contiguous",
                           fmt::format("trial '{}' resumes after other trials",
                                       s.trial_names[s.trial[i]]));
    }
  }
}

std::vector<TrialSpan> TrialSpans(const GraspSamples& s) {
  std::vector<TrialSpan> spans;
  for (std::int64_t i = 0; i < s.size(); ++i) {
    if (i == 0 || s.trial[i] != s.trial[i - 1]) spans.push_back({s.trial[i], i, i});
    spans.back().end = i + 1;
  }
  return spans;
}

std::vector<WindowRange> Windows(const GraspSamples& s, int length) {
  if (length < 1) throw ConfigError(fmt::format("window length must be >= 1, got {}", length));
  std::vector<WindowRange> w(static_cast<std::size_t>(s.size()));
  for (const auto& span : TrialSpans(s))
    for (std::int64_t r = span.begin; r < span.end; ++r)
      w[static_cast<std::size_t>(r)] = {std::max(span.begin, r + 1 - length), r + 1};
  return w;
}

// Every per-row field of GraspSamples is copied here and in Concatenate below, and nowhere
// else: a new field is two edits in this file.
GraspSamples SelectRows(const GraspSamples& s, const std::vector<bool>& keep) {
  if (keep.size() != static_cast<std::size_t>(s.size()))
    throw Error(fmt::format("SelectRows: {} flags for {} rows", keep.size(), s.size()));
  GraspSamples out;
  out.class_names = s.class_names;
  out.trial_names = s.trial_names;
  out.subject_names = s.subject_names;
  out.object_names = s.object_names;
  out.image_height = s.image_height;
  out.image_width = s.image_width;
  out.crop_height = s.crop_height;
  out.crop_width = s.crop_width;
  out.provenance = s.provenance;
  out.source = s.source;
  std::vector<std::size_t> rows;
  for (std::size_t i = 0; i < keep.size(); ++i)
    if (keep[i]) rows.push_back(i);
  const auto image_bytes = static_cast<std::size_t>(s.image_height) * static_cast<std::size_t>(s.image_width) * 3;
  const auto crop_bytes = static_cast<std::size_t>(s.crop_height) * static_cast<std::size_t>(s.crop_width) * 3;
  const auto m = static_cast<Eigen::Index>(rows.size());
  if (s.has_gaze()) out.gaze_rel.resize(m, s.gaze_rel.cols());
  if (s.has_vr()) {
    out.vr_hand.resize(m, s.vr_hand.cols());
    out.vr_gaze.resize(m, s.vr_gaze.cols());
  }
  for (Eigen::Index k = 0; k < m; ++k) {
    const std::size_t i = rows[static_cast<std::size_t>(k)];
    const auto row = static_cast<Eigen::Index>(i);
    out.label.push_back(s.label[i]);
    out.trial.push_back(s.trial[i]);
    out.subject.push_back(s.subject[i]);
    out.object.push_back(s.object[i]);
    out.frame_index.push_back(s.frame_index[i]);
    out.touch_frame.push_back(s.touch_frame[i]);
    out.time_s.push_back(s.time_s[i]);
    if (s.has_images())
      out.image.insert(out.image.end(), s.image.begin() + static_cast<std::ptrdiff_t>(i * image_bytes),
                       s.image.begin() + static_cast<std::ptrdiff_t>((i + 1) * image_bytes));
    if (s.has_crops())
      out.hand_crop.insert(out.hand_crop.end(), s.hand_crop.begin() + static_cast<std::ptrdiff_t>(i * crop_bytes),
                           s.hand_crop.begin() + static_cast<std::ptrdiff_t>((i + 1) * crop_bytes));
    if (!s.gaze_valid.empty()) out.gaze_valid.push_back(s.gaze_valid[i]);
    if (s.has_gaze()) out.gaze_rel.row(k) = s.gaze_rel.row(row);
    if (s.has_vr()) {
      out.vr_hand.row(k) = s.vr_hand.row(row);
      out.vr_gaze.row(k) = s.vr_gaze.row(row);
    }
  }
  return out;
}

GraspSamples SelectTrials(const GraspSamples& s, const std::vector<bool>& keep_trial) {
  if (keep_trial.size() != s.trial_names.size())
    throw Error(fmt::format("SelectTrials: {} flags for {} trials", keep_trial.size(),
                            s.trial_names.size()));
  std::vector<bool> keep(static_cast<std::size_t>(s.size()));
  for (std::size_t i = 0; i < keep.size(); ++i) keep[i] = keep_trial[static_cast<std::size_t>(s.trial[i])];
  return SelectRows(s, keep);
}

GraspSamples Concatenate(const std::vector<GraspSamples>& parts) {
  if (parts.empty()) throw Error("Concatenate: no sample sets");
  if (parts.size() == 1) return parts.front();
  GraspSamples o;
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
  ValidateGraspSamples(o);
  return o;
}

void WriteGraspSamples(const fs::path& path, const GraspSamples& s) {
  ValidateGraspSamples(s);
  H5Writer w(path, kGraspSamplesFormat, kGraspSamplesVersion);
  w.WriteProvenance(s.provenance);
  w.WriteStrings("/classes/names", s.class_names);
  w.WriteStrings("/trials/names", s.trial_names);
  w.WriteStrings("/subjects/names", s.subject_names);
  w.WriteStrings("/objects/names", s.object_names);
  w.WriteVector<std::int32_t>("/frames/label", s.label);
  w.WriteVector<std::int32_t>("/frames/trial", s.trial);
  w.WriteVector<std::int32_t>("/frames/subject", s.subject);
  w.WriteVector<std::int32_t>("/frames/object", s.object);
  w.WriteVector<std::int32_t>("/frames/frame_index", s.frame_index);
  w.WriteVector<std::int32_t>("/frames/touch_frame", s.touch_frame);
  w.WriteVector<double>("/frames/time_s", s.time_s, "s");
  const auto n = static_cast<hsize_t>(s.size());
  if (s.has_images())
    w.WriteArray<std::uint8_t>("/frames/image", s.image.data(),
                               {n, static_cast<hsize_t>(s.image_height),
                                static_cast<hsize_t>(s.image_width), 3});
  if (s.has_crops())
    w.WriteArray<std::uint8_t>("/frames/hand_crop", s.hand_crop.data(),
                               {n, static_cast<hsize_t>(s.crop_height),
                                static_cast<hsize_t>(s.crop_width), 3});
  if (s.has_images()) w.SetAttr("/frames/image", "channel_order", "RGB");
  if (s.has_crops()) w.SetAttr("/frames/hand_crop", "channel_order", "RGB");
  if (s.has_gaze()) {
    WriteRowMatrix(w, "/frames/gaze_rel", s.gaze_rel, "px");
    w.WriteVector<std::uint8_t>("/frames/gaze_valid", s.gaze_valid);
  }
  if (s.has_vr()) {
    WriteRowMatrix(w, "/frames/vr_hand", s.vr_hand, "mm");
    WriteRowMatrix(w, "/frames/vr_gaze", s.vr_gaze, "mm");
  }
  w.SetAttr("/", "num_frames", static_cast<std::int64_t>(s.size()));
  w.Commit();
}

fs::path ResolveGraspSamplesPath(const fs::path& file_or_dir) {
  if (fs::is_directory(file_or_dir)) {
    const auto inner = file_or_dir / "samples.h5";
    if (!fs::exists(inner))
      throw IoError(fmt::format("{}: a folder without samples.h5 (expected a {} file or a "
                                "folder holding samples.h5)",
                                file_or_dir.string(), kGraspSamplesFormat));
    return inner;
  }
  return file_or_dir;
}

GraspSamples ReadGraspSamples(const fs::path& file_or_dir, const ReadGraspOptions& options) {
  const auto path = ResolveGraspSamplesPath(file_or_dir);
  H5Reader r(path, kGraspSamplesFormat, kGraspSamplesVersion);
  GraspSamples s;
  s.source = path.string();
  s.provenance = r.ReadProvenance();
  s.class_names = r.ReadStrings("/classes/names");
  s.trial_names = r.ReadStrings("/trials/names");
  s.subject_names = r.ReadStrings("/subjects/names");
  s.object_names = r.ReadStrings("/objects/names");
  s.label = r.ReadVector<std::int32_t>("/frames/label");
  const auto n = static_cast<std::int64_t>(s.label.size());
  s.trial = r.ReadVector<std::int32_t>("/frames/trial", n);
  s.subject = r.ReadVector<std::int32_t>("/frames/subject", n);
  s.object = r.ReadVector<std::int32_t>("/frames/object", n);
  s.frame_index = r.ReadVector<std::int32_t>("/frames/frame_index", n);
  s.touch_frame = r.ReadVector<std::int32_t>("/frames/touch_frame", n);
  s.time_s = r.ReadVector<double>("/frames/time_s", n, "s");
  if (options.images) {
    for (const auto& [name, bytes, h, w] :
         {std::tuple{"/frames/image", &s.image, &s.image_height, &s.image_width},
          std::tuple{"/frames/hand_crop", &s.hand_crop, &s.crop_height, &s.crop_width}}) {
      if (!r.Has(name)) continue;
      auto a = r.ReadArray<std::uint8_t>(name, {n, -1, -1, 3});
      *h = static_cast<int>(a.dims[1]);
      *w = static_cast<int>(a.dims[2]);
      *bytes = std::move(a.data);
    }
  }
  if (r.Has("/frames/gaze_rel")) {
    s.gaze_rel = ReadRowMatrix(r, "/frames/gaze_rel", n, 2, "px");
    s.gaze_valid = r.ReadVector<std::uint8_t>("/frames/gaze_valid", n);
  }
  if (r.Has("/frames/vr_hand") || r.Has("/frames/vr_gaze")) {
    s.vr_hand = ReadRowMatrix(r, "/frames/vr_hand", n, kVrHandDims, "mm");
    s.vr_gaze = ReadRowMatrix(r, "/frames/vr_gaze", n, 3, "mm");
  }
  ValidateGraspSamples(s);
  return s;
}

}  // namespace handpose::io
