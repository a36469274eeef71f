// Shared MocapRecording helpers and the format-dispatching ReadMocap.
#include "handpose/mocap/mocap.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <fstream>
#include <limits>

#include <fmt/format.h>

#include "handpose/core/error.hpp"
#include "handpose/mocap/c3d.hpp"
#include "handpose/mocap/qualisys_tsv.hpp"
#include "handpose/mocap/vicon_csv.hpp"

namespace handpose::io {

void RepairLog::Add(std::string_view key, std::int64_t count) {
  if (count == 0) return;
  for (auto& [k, c] : entries_) {
    if (k == key) {
      c += count;
      return;
    }
  }
  entries_.emplace_back(std::string(key), count);
}

std::int64_t RepairLog::Count(std::string_view key) const {
  for (const auto& [k, c] : entries_)
    if (k == key) return c;
  return 0;
}

std::string RepairLog::Summary() const {
  std::string out;
  for (const auto& [k, c] : entries_) {
    if (!out.empty()) out += ", ";
    out += fmt::format("{}={}", k, c);
  }
  return out;
}

std::optional<int> MocapRecording::MarkerIndex(std::string_view label) const {
  for (std::size_t i = 0; i < marker_labels.size(); ++i)
    if (marker_labels[i] == label) return static_cast<int>(i);
  return std::nullopt;
}

const MocapChannel* MocapRecording::FindOutput(std::string_view name) const {
  for (const auto& c : model_outputs)
    if (c.name == name) return &c;
  return nullptr;
}

void MocapRecording::CheckInvariants(const std::string& context) const {
  const int f = num_frames();
  const int m = num_markers();
  auto fail = [&](const std::string& record, const std::string& expected, const std::string& got) {
    throw InputError::At(context, record, expected, got);
  };
  if (!(rate_hz > 0.0) || !std::isfinite(rate_hz)) fail("rate_hz", "a positive finite rate", fmt::format("{}", rate_hz));
  if (visible.rows() != f || visible.cols() != m)
    fail("visible", fmt::format("{} x {}", f, m), fmt::format("{} x {}", visible.rows(), visible.cols()));
  if (residual_mm.rows() != f || residual_mm.cols() != m)
    fail("residual_mm", fmt::format("{} x {}", f, m), fmt::format("{} x {}", residual_mm.rows(), residual_mm.cols()));
  for (int i = 0; i < f; ++i) {
    if (positions_mm[i].cols() != m)
      fail(fmt::format("positions_mm[{}]", i), fmt::format("{} columns", m), fmt::format("{}", positions_mm[i].cols()));
    for (int j = 0; j < m; ++j) {
      const bool finite = positions_mm[i].col(j).allFinite();
      const bool all_nan = positions_mm[i].col(j).array().isNaN().all();
      if (visible(i, j) != finite || (!finite && !all_nan))
        fail(fmt::format("frame {} marker {}", i, marker_labels[j]),
             "visible samples finite and invisible samples NaN in x, y and z",
             fmt::format("visible={} position=({}, {}, {})", visible(i, j), positions_mm[i](0, j),
                         positions_mm[i](1, j), positions_mm[i](2, j)));
    }
  }
  for (const auto& c : model_outputs) {
    const auto k = static_cast<Eigen::Index>(c.components.size());
    if (c.values.rows() != f || c.values.cols() != k || c.units.size() != c.components.size())
      fail("model output " + c.name, fmt::format("{} x {} values and {} units", f, k, k),
           fmt::format("{} x {} values and {} units", c.values.rows(), c.values.cols(), c.units.size()));
  }
}

MocapRecording MakeEmptyRecording(int frames, std::vector<std::string> labels, double rate_hz) {
  MocapRecording rec;
  rec.rate_hz = rate_hz;
  const auto m = static_cast<Eigen::Index>(labels.size());
  rec.marker_labels = std::move(labels);
  rec.positions_mm.assign(static_cast<std::size_t>(frames),
                          Eigen::Matrix3Xd::Constant(3, m, std::numeric_limits<double>::quiet_NaN()));
  rec.visible.setConstant(frames, m, false);
  rec.residual_mm.setConstant(frames, m, std::numeric_limits<double>::quiet_NaN());
  return rec;
}

MocapRecording ReadMocap(const std::filesystem::path& path) {
  std::string ext = path.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char ch) { return std::tolower(ch); });
  if (ext == ".c3d") return ReadC3d(path);
  if (ext == ".csv") return ReadViconCsv(path);
  if (ext == ".tsv") return ReadQualisysTsv(path);
  std::ifstream in(path, std::ios::binary);
  if (!in) throw IoError(fmt::format("{}: cannot open for reading", path.string()));
  char head[16] = {};
  in.read(head, sizeof head);
  const auto n = in.gcount();
  if (n >= 2 && static_cast<unsigned char>(head[1]) == 0x50) return ReadC3d(path);
  const std::string text(head, static_cast<std::size_t>(n));
  if (text.rfind("NO_OF_FRAMES", 0) == 0) return ReadQualisysTsv(path);
  if (text.rfind("Trajectories", 0) == 0 || text.rfind("TRAJECTORIES", 0) == 0 ||
      text.rfind("Model Outputs", 0) == 0 || text.rfind("Devices", 0) == 0 || text.rfind("Title", 0) == 0)
    return ReadViconCsv(path);
  throw InputError::At(path.string(), "", "a .c3d, Vicon Nexus .csv or Qualisys .tsv file",
                       "unknown extension '" + ext + "' and unrecognised content");
}

}  // namespace handpose::io
