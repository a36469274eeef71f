// Qualisys TSV (3D) reader. QTM writes missing markers as empty cells or, in
// older exports, as 0.000 triplets; both become invisible samples.
#include "handpose/mocap/qualisys_tsv.hpp"

#include <cctype>
#include <charconv>
#include <cmath>
#include <limits>
#include <map>

#include <fmt/format.h>

#include "handpose/core/atomic_file.hpp"
#include "handpose/core/error.hpp"
#include "handpose/core/input_limits.hpp"

namespace handpose::io {
namespace {

std::vector<std::string> SplitTabs(std::string_view line) {
  std::vector<std::string> cells;
  std::size_t start = 0;
  for (std::size_t i = 0; i <= line.size(); ++i) {
    if (i == line.size() || line[i] == '\t') {
      std::string_view c = line.substr(start, i - start);
      while (!c.empty() && c.back() == ' ') c.remove_suffix(1);
      while (!c.empty() && c.front() == ' ') c.remove_prefix(1);
      cells.emplace_back(c);
      start = i + 1;
    }
  }
  return cells;
}

// Strict: the whole cell, no sign prefix, no blanks (Qualisys writes neither).
bool ParseTsvNumber(const std::string& s, double* v) {
  if (s.empty()) return false;
  auto [ptr, ec] = std::from_chars(s.data(), s.data() + s.size(), *v);
  return ec == std::errc() && ptr == s.data() + s.size();
}

bool IsHeaderKey(const std::string& s) {
  if (s.empty()) return false;
  for (char ch : s)
    if (!(std::isupper(static_cast<unsigned char>(ch)) || ch == '_' || std::isdigit(static_cast<unsigned char>(ch))))
      return false;
  return std::isupper(static_cast<unsigned char>(s[0])) != 0;
}

}  // namespace

MocapRecording ReadQualisysTsv(const std::filesystem::path& path) {
  const std::string file = path.string();
  const std::string text = ReadFile(path);
  auto fail = [&](std::size_t line0, std::size_t col0, const std::string& expected, const std::string& got) {
    const std::string where = col0 == std::string::npos ? fmt::format("line {}", line0 + 1)
                                                        : fmt::format("line {}, column {}", line0 + 1, col0 + 1);
    throw InputError::At(file, where, expected, got);
  };
  std::vector<std::string> lines;
  for (std::size_t start = 0; start < text.size();) {
    std::size_t end = text.find('\n', start);
    if (end == std::string::npos) end = text.size();
    std::string l = text.substr(start, end - start);
    if (!l.empty() && l.back() == '\r') l.pop_back();
    lines.push_back(std::move(l));
    start = end + 1;
  }
  std::map<std::string, std::vector<std::string>> header;
  std::size_t i = 0;
  for (; i < lines.size(); ++i) {
    auto cells = SplitTabs(lines[i]);
    if (!IsHeaderKey(cells[0])) break;
    header[cells[0]] = std::vector<std::string>(cells.begin() + 1, cells.end());
  }
  auto value = [&](const std::string& key) -> std::string {
    auto it = header.find(key);
    return it == header.end() || it->second.empty() ? std::string() : it->second[0];
  };
  if (header.empty()) fail(0, 0, "a Qualisys header line such as NO_OF_FRAMES", lines.empty() ? "an empty file" : input::Quote(lines[0]));
  double rate = 0;
  if (!ParseTsvNumber(value("FREQUENCY"), &rate) || !(rate > 0) || !std::isfinite(rate))
    throw InputError::At(file, "header FREQUENCY", "a positive number", input::Quote(value("FREQUENCY")));
  auto names_it = header.find("MARKER_NAMES");
  if (names_it == header.end()) throw InputError::At(file, "header MARKER_NAMES", "marker names", "no such line");
  std::vector<std::string> names = names_it->second;
  while (!names.empty() && names.back().empty()) names.pop_back();
  if (names.empty()) throw InputError::At(file, "header MARKER_NAMES", "at least one marker name", "none");
  if (!value("NO_OF_MARKERS").empty() && value("NO_OF_MARKERS") != std::to_string(names.size()))
    throw InputError::At(file, "header NO_OF_MARKERS", fmt::format("{} (the MARKER_NAMES count)", names.size()),
                         input::Quote(value("NO_OF_MARKERS")));
  const std::string data_included = value("DATA_INCLUDED");
  if (!data_included.empty() && data_included != "3D")
    throw InputError::At(file, "header DATA_INCLUDED", "3D", input::Quote(data_included));
  const std::size_t m = names.size();
  // Column row "Frame Time name X ..." (QTM >= 2.x); older exports go straight to numbers.
  std::size_t col0 = 0;
  bool has_frame_column = false;
  if (i < lines.size()) {
    auto cells = SplitTabs(lines[i]);
    if (cells[0] == "Frame") {
      has_frame_column = true;
      col0 = cells.size() > 1 && cells[1] == "Time" ? 2 : 1;
      ++i;
    }
  }
  MocapRecording rec;
  std::vector<std::vector<double>> rows;
  std::int64_t first_frame = 1;
  std::int64_t prev_frame = 0;
  std::int64_t zero = 0, empty = 0, partial = 0;
  for (; i < lines.size(); ++i) {
    if (lines[i].empty()) continue;
    auto cells = SplitTabs(lines[i]);
    if (cells.size() < col0 + 3 * m)
      fail(i, std::string::npos, fmt::format("{} tab-separated columns", col0 + 3 * m), std::to_string(cells.size()));
    if (has_frame_column) {
      std::int64_t frame = 0;
      auto [ptr, ec] = std::from_chars(cells[0].data(), cells[0].data() + cells[0].size(), frame);
      if (ec != std::errc() || ptr != cells[0].data() + cells[0].size()) fail(i, 0, "a frame number", input::Quote(cells[0]));
      if (rows.empty()) first_frame = frame;
      else if (prev_frame == std::numeric_limits<std::int64_t>::max())
        fail(i, 0, fmt::format("no frame after frame {}", prev_frame), std::to_string(frame));
      else if (frame != prev_frame + 1) fail(i, 0, fmt::format("frame {}", prev_frame + 1), std::to_string(frame));
      prev_frame = frame;
    }
    std::vector<double> v(3 * m, std::numeric_limits<double>::quiet_NaN());
    for (std::size_t k = 0; k < 3 * m; ++k) {
      const std::string& c = cells[col0 + k];
      if (c.empty()) continue;
      if (!ParseTsvNumber(c, &v[k])) fail(i, col0 + k, "a number or an empty cell", input::Quote(c));
      if (!std::isfinite(v[k])) v[k] = std::numeric_limits<double>::quiet_NaN();
    }
    rows.push_back(std::move(v));
  }
  if (rows.empty()) throw InputError::At(file, "data", "at least one frame", "none");
  std::int64_t declared = -1;
  if (!value("NO_OF_FRAMES").empty()) {
    auto s = value("NO_OF_FRAMES");
    auto [ptr, ec] = std::from_chars(s.data(), s.data() + s.size(), declared);
    if (ec != std::errc() || ptr != s.data() + s.size())
      throw InputError::At(file, "header NO_OF_FRAMES", "an integer", input::Quote(s));
  }
  rec = MakeEmptyRecording(static_cast<int>(rows.size()), names, rate);
  if (declared >= 0 && declared != static_cast<std::int64_t>(rows.size()))
    rec.repairs.Add("tsv.frame_count_differs_from_header");
  rec.first_frame = first_frame;
  rec.metadata.source_format = "qualisys-tsv";
  rec.metadata.manufacturer = "Qualisys";
  rec.metadata.source_point_units = "mm";
  for (std::size_t f = 0; f < rows.size(); ++f) {
    for (std::size_t j = 0; j < m; ++j) {
      const double x = rows[f][3 * j], y = rows[f][3 * j + 1], z = rows[f][3 * j + 2];
      const int finite = std::isfinite(x) + std::isfinite(y) + std::isfinite(z);
      if (finite == 0) {
        ++empty;
        continue;
      }
      if (finite < 3) {
        ++partial;
        continue;
      }
      if (x == 0.0 && y == 0.0 && z == 0.0) {
        ++zero;
        continue;
      }
      rec.positions_mm[f].col(static_cast<Eigen::Index>(j)) = Eigen::Vector3d(x, y, z);
      rec.visible(static_cast<Eigen::Index>(f), static_cast<Eigen::Index>(j)) = true;
    }
  }
  rec.repairs.Add("tsv.empty_sample_missing", empty);
  rec.repairs.Add("tsv.partial_sample_missing", partial);
  rec.repairs.Add("tsv.zero_position_missing", zero);
  return rec;
}

}  // namespace handpose::io
