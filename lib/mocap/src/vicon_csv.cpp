// Vicon Nexus CSV reader/writer. Nexus writes one block per data kind, each
// with its own rate and header rows; we keep Trajectories (markers) and Model
// Outputs (named channels) and skip the rest (Devices, Joints, ...).
#include "handpose/mocap/vicon_csv.hpp"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <limits>
#include <map>
#include <optional>

#include <fmt/format.h>

#include "handpose/core/atomic_file.hpp"
#include "handpose/core/error.hpp"
#include "handpose/core/units.hpp"
#include "handpose/core/input_limits.hpp"
#include "handpose/core/text_fields.hpp"
#include "subject_prefix.hpp"

namespace handpose::io {
namespace {


std::string TrimCell(std::string_view s) {
  std::size_t b = 0;
  std::size_t e = s.size();
  while (b < e && (s[b] == ' ' || s[b] == '\t')) ++b;
  while (e > b && (s[e - 1] == ' ' || s[e - 1] == '\t')) --e;
  s = s.substr(b, e - b);
  if (s.size() >= 2 && s.front() == '"' && s.back() == '"') s = s.substr(1, s.size() - 2);
  return std::string(s);
}

std::vector<std::string> SplitCsv(std::string_view line) {
  std::vector<std::string> cells;
  std::size_t start = 0;
  bool quoted = false;
  for (std::size_t i = 0; i <= line.size(); ++i) {
    if (i < line.size() && line[i] == '"') quoted = !quoted;
    if (i == line.size() || (line[i] == ',' && !quoted)) {
      cells.push_back(TrimCell(line.substr(start, i - start)));
      start = i + 1;
    }
  }
  return cells;
}

bool Blank(const std::vector<std::string>& cells) {
  return std::all_of(cells.begin(), cells.end(), [](const std::string& c) { return c.empty(); });
}

// Cells are trimmed already (TrimCell), so the shared strict parser reads them exactly as the
// reader's own did: an optional '+', then the whole cell as one number.
bool ParseCellNumber(const std::string& s, double* v) {
  const std::optional<double> parsed = text::ParseDouble(s);
  if (parsed) *v = *parsed;
  return parsed.has_value();
}

bool ParseInt(const std::string& s, std::int64_t* v) {
  if (s.empty()) return false;
  auto [ptr, ec] = std::from_chars(s.data(), s.data() + s.size(), *v);
  return ec == std::errc() && ptr == s.data() + s.size();
}

std::string Lower(std::string s) {
  for (auto& ch : s) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
  return s;
}

struct Column {
  std::size_t index;  // cell index in the row
  std::string component;
  std::string unit;
};
struct Group {
  std::string name;
  std::size_t line;  // names line, for messages
  std::size_t column;
  std::vector<Column> columns;
};
struct Block {
  std::string kind;  // "trajectories" | "model outputs"
  double rate_hz = 0;
  bool has_units = false;
  std::size_t units_line = 0;
  std::vector<Group> groups;
  std::vector<std::int64_t> frames;
  std::vector<std::vector<double>> rows;  // per data row, one value per flattened column
};

std::string Where(std::size_t line, std::size_t column) {
  return column == 0 ? fmt::format("line {}", line) : fmt::format("line {}, column {}", line, column);
}

std::string ShortestNumber(double v) {
  char buf[64];
  auto [ptr, ec] = std::to_chars(buf, buf + sizeof buf, v);
  (void)ec;
  return std::string(buf, ptr);
}


}  // namespace

MocapRecording ReadViconCsv(const std::filesystem::path& path) {
  const std::string file = path.string();
  const std::string text = ReadFile(path);
  std::vector<std::vector<std::string>> lines;
  {
    std::size_t start = 0;
    while (start < text.size()) {
      std::size_t end = text.find('\n', start);
      if (end == std::string::npos) end = text.size();
      std::string_view l(text.data() + start, end - start);
      if (!l.empty() && l.back() == '\r') l.remove_suffix(1);
      lines.push_back(SplitCsv(l));
      start = end + 1;
    }
  }
  auto fail = [&](std::size_t line0, std::size_t col0, const std::string& expected, const std::string& got) {
    throw InputError::At(file, Where(line0 + 1, col0 == std::string::npos ? 0 : col0 + 1), expected, got);
  };
  constexpr std::size_t kNoCol = std::string::npos;
  RepairLog repairs;
  std::vector<Block> blocks;
  std::size_t i = 0;
  bool seen_block = false;
  while (i < lines.size()) {
    if (Blank(lines[i])) {
      ++i;
      continue;
    }
    const std::string head = Lower(lines[i][0]);
    const bool known = head == "trajectories" || head == "model outputs";
    // A block name is followed by a numeric rate line; preamble lines (Title, Date, ...) are not.
    double rate = 0;
    const bool looks_like_block = i + 1 < lines.size() && !lines[i + 1].empty() && ParseCellNumber(lines[i + 1][0], &rate);
    if (!known) {
      if (looks_like_block && seen_block) repairs.Add("csv.block_skipped");
      if (looks_like_block) seen_block = true;
      while (i < lines.size() && !Blank(lines[i])) ++i;  // skip the whole block / preamble paragraph
      continue;
    }
    seen_block = true;
    Block b;
    b.kind = head;
    if (!looks_like_block) fail(i + 1, 0, "the block's rate (a number) below " + input::Quote(lines[i][0]),
                                i + 1 < lines.size() && !lines[i + 1].empty() ? input::Quote(lines[i + 1][0]) : "nothing");
    if (!(rate > 0) || !std::isfinite(rate)) fail(i + 1, 0, "a positive rate", input::Quote(lines[i + 1][0]));
    b.rate_hz = rate;
    if (i + 3 >= lines.size()) fail(lines.size() - 1, kNoCol, "names and axis rows after the rate", "end of file");
    const auto& names = lines[i + 2];
    const auto& axis = lines[i + 3];
    const std::string a0 = Lower(axis.empty() ? "" : axis[0]);
    if (a0 != "frame" && a0 != "field #") fail(i + 3, 0, "'Frame' or 'Field #'", axis.empty() ? "nothing" : input::Quote(axis[0]));
    const std::size_t cstart = axis.size() > 1 && Lower(axis[1]) == "sub frame" ? 2 : 1;
    std::size_t row = i + 4;
    std::vector<std::string> units;
    if (row < lines.size() && !Blank(lines[row]) && lines[row][0].empty()) {
      units = lines[row];
      b.has_units = true;
      b.units_line = row;
      ++row;
    }
    for (std::size_t c = cstart; c < axis.size(); ++c) {
      if (axis[c].empty()) continue;
      const bool new_name = c < names.size() && !names[c].empty();
      if (new_name) b.groups.push_back(Group{names[c], i + 2, c, {}});
      if (b.groups.empty()) fail(i + 2, c, "a name above the first data column", "an empty cell");
      b.groups.back().columns.push_back(Column{c, axis[c], c < units.size() ? units[c] : ""});
    }
    if (b.groups.empty()) fail(i + 3, kNoCol, "at least one data column", "none");
    std::size_t ncols = 0;
    for (const auto& g : b.groups) ncols += g.columns.size();
    for (; row < lines.size() && !Blank(lines[row]); ++row) {
      const auto& cells = lines[row];
      std::int64_t frame = 0;
      if (!ParseInt(cells[0], &frame)) fail(row, 0, "a frame number", input::Quote(cells[0]));
      // Compared as "frame - 1 == previous" would overflow at INT64_MIN, "previous + 1" at INT64_MAX.
      if (!b.frames.empty() && (b.frames.back() == std::numeric_limits<std::int64_t>::max() ||
                                frame != b.frames.back() + 1))
        fail(row, 0,
             b.frames.back() == std::numeric_limits<std::int64_t>::max()
                 ? fmt::format("no frame after frame {}", b.frames.back())
                 : fmt::format("frame {}", b.frames.back() + 1),
             std::to_string(frame));
      if (cstart == 2) {
        std::int64_t sub = 0;
        if (cells.size() < 2 || !ParseInt(cells[1], &sub))
          fail(row, 1, "a sub-frame number", cells.size() < 2 ? "nothing" : input::Quote(cells[1]));
        if (sub != 0) fail(row, 1, "sub frame 0 (one row per frame)", std::to_string(sub));
      }
      std::vector<double> values;
      values.reserve(ncols);
      for (const auto& g : b.groups) {
        for (const auto& col : g.columns) {
          double v = kNaN;
          if (col.index < cells.size() && !cells[col.index].empty()) {
            if (!ParseCellNumber(cells[col.index], &v))
              fail(row, col.index, "a number or an empty cell", input::Quote(cells[col.index]));
            if (!std::isfinite(v)) {
              repairs.Add("csv.nonfinite_cell_missing");
              v = kNaN;
            }
          }
          values.push_back(v);
        }
      }
      b.frames.push_back(frame);
      b.rows.push_back(std::move(values));
    }
    if (b.frames.empty()) fail(row < lines.size() ? row : lines.size() - 1, kNoCol, "at least one data row", "none");
    blocks.push_back(std::move(b));
    i = row;
  }
  const Block* traj = nullptr;
  const Block* model = nullptr;
  for (const auto& b : blocks) {
    if (b.kind == "trajectories" && !traj) traj = &b;
    if (b.kind == "model outputs" && !model) model = &b;
  }
  if (!traj && !model)
    throw InputError::At(file, "", "a Trajectories or Model Outputs block", "none");
  if (traj && model && std::abs(traj->rate_hz - model->rate_hz) > 1e-9 * traj->rate_hz)
    throw InputError::At(file, "Model Outputs rate", fmt::format("the Trajectories rate {} Hz", traj->rate_hz),
                         fmt::format("{} Hz", model->rate_hz));
  std::int64_t first = std::numeric_limits<std::int64_t>::max();
  std::int64_t last = std::numeric_limits<std::int64_t>::min();
  for (const Block* b : {traj, model}) {
    if (!b) continue;
    first = std::min(first, b->frames.front());
    last = std::max(last, b->frames.back());
  }
  if (traj && model && (traj->frames.front() != model->frames.front() || traj->frames.back() != model->frames.back()))
    repairs.Add("csv.block_frame_ranges_differ");
  // Every frame of the recording is one allocated column, so the span must be
  // described by rows of the file: blocks with a gap between their frame
  // ranges (or a span beyond the int frame index) are refused, not allocated.
  std::int64_t rows_total = 0;
  for (const Block* b : {traj, model})
    if (b) rows_total += static_cast<std::int64_t>(b->frames.size());
  // Unsigned arithmetic: frame numbers anywhere in int64 must not overflow the subtraction.
  const std::uint64_t span = static_cast<std::uint64_t>(last) - static_cast<std::uint64_t>(first) + 1;
  if (span == 0 || span > static_cast<std::uint64_t>(rows_total) || span > static_cast<std::uint64_t>(input::kMaxMocapFrames)) {
    auto range = [](const Block* b) {
      return b ? fmt::format("{}..{}", b->frames.front(), b->frames.back()) : std::string("none");
    };
    throw InputError::At(file, "Trajectories and Model Outputs frames",
                         fmt::format("blocks whose frame ranges overlap or touch, spanning at most {} frames",
                                     input::kMaxMocapFrames),
                         fmt::format("Trajectories frames {}, Model Outputs frames {}", range(traj), range(model)));
  }
  const int nf = static_cast<int>(span);

  std::vector<std::string> all_names;
  for (const Block* b : {traj, model})
    if (b)
      for (const auto& g : b->groups) all_names.push_back(g.name);
  const std::string prefix = detail::CommonSubjectPrefix(all_names);
  auto strip = [&](const std::string& n) { return !prefix.empty() && n.rfind(prefix, 0) == 0 ? n.substr(prefix.size()) : n; };

  std::vector<std::string> labels;
  if (traj)
    for (const auto& g : traj->groups) labels.push_back(strip(g.name));
  MocapRecording rec = MakeEmptyRecording(nf, labels, traj ? traj->rate_hz : model->rate_hz);
  rec.first_frame = first;
  rec.metadata.source_format = "vicon-csv";
  if (!prefix.empty()) rec.metadata.subject = prefix.substr(0, prefix.size() - 1);
  rec.repairs = repairs;
  if (traj) {
    std::vector<double> to_mm(traj->groups.size(), 1.0);
    std::string source_units;
    for (std::size_t m = 0; m < traj->groups.size(); ++m) {
      const auto& g = traj->groups[m];
      if (g.columns.size() != 3 || Lower(g.columns[0].component) != "x" || Lower(g.columns[1].component) != "y" ||
          Lower(g.columns[2].component) != "z")
        fail(g.line, g.column, "trajectory " + input::Quote(g.name) + " with columns X, Y, Z",
             fmt::format("{} columns starting {}", g.columns.size(), input::Quote(g.columns[0].component)));
      if (!traj->has_units) continue;
      const std::string u = Lower(g.columns[0].unit);
      if (u == "mm") to_mm[m] = 1.0;
      else if (u == "cm") to_mm[m] = kMmPerCm;
      else if (u == "m") to_mm[m] = 1000.0;
      else fail(traj->units_line, g.columns[0].index, "a length unit mm, cm or m", input::Quote(g.columns[0].unit));
      if (source_units.empty()) source_units = g.columns[0].unit;
    }
    if (!traj->has_units) {
      rec.repairs.Add("csv.units_row_missing_assumed_mm");
      source_units = "mm";
    }
    rec.metadata.source_point_units = source_units;
    std::int64_t empty = 0, partial = 0, overflow = 0;
    for (std::size_t r = 0; r < traj->frames.size(); ++r) {
      const int f = static_cast<int>(traj->frames[r] - first);
      const auto& v = traj->rows[r];
      for (int m = 0; m < static_cast<int>(traj->groups.size()); ++m) {
        const double x = v[3 * static_cast<std::size_t>(m)];
        const double y = v[3 * static_cast<std::size_t>(m) + 1];
        const double z = v[3 * static_cast<std::size_t>(m) + 2];
        const int finite = std::isfinite(x) + std::isfinite(y) + std::isfinite(z);
        const Eigen::Vector3d p_mm = Eigen::Vector3d(x, y, z) * to_mm[static_cast<std::size_t>(m)];
        if (finite == 3 && !p_mm.allFinite()) {
          ++overflow;  // e.g. 1e307 m: finite in the file, infinite in mm
        } else if (finite == 3) {
          rec.positions_mm[static_cast<std::size_t>(f)].col(m) = p_mm;
          rec.visible(f, m) = true;
        } else if (finite == 0) {
          ++empty;
        } else {
          ++partial;  // no partial markers: the whole sample becomes a gap
        }
      }
    }
    rec.repairs.Add("csv.empty_sample_missing", empty);
    rec.repairs.Add("csv.partial_sample_missing", partial);
    rec.repairs.Add("csv.overflow_sample_missing", overflow);
  }
  if (model) {
    std::size_t offset = 0;
    for (const auto& g : model->groups) {
      MocapChannel ch;
      ch.name = strip(g.name);
      for (const auto& c : g.columns) {
        ch.components.push_back(c.component);
        ch.units.push_back(c.unit);
      }
      ch.values.setConstant(nf, static_cast<Eigen::Index>(g.columns.size()), kNaN);
      for (std::size_t r = 0; r < model->frames.size(); ++r) {
        const auto f = static_cast<Eigen::Index>(model->frames[r] - first);
        for (std::size_t k = 0; k < g.columns.size(); ++k)
          ch.values(f, static_cast<Eigen::Index>(k)) = model->rows[r][offset + k];
      }
      offset += g.columns.size();
      rec.model_outputs.push_back(std::move(ch));
    }
  }
  return rec;
}

void WriteViconCsv(const std::filesystem::path& path, const MocapRecording& recording) {
  const std::string file = path.string();
  recording.CheckInvariants(file);
  const int nf = recording.num_frames();
  if (nf == 0) throw InputError::At(file, "recording", "at least one frame", "0 frames");
  const std::string prefix = recording.metadata.subject.empty() ? "" : recording.metadata.subject + ":";
  std::string out;
  auto header = [&](const std::string& name, const std::vector<std::pair<std::string, std::size_t>>& groups,
                    const std::vector<std::string>& comps, const std::vector<std::string>& units) {
    out += name + "\r\n" + ShortestNumber(recording.rate_hz) + "\r\n,";
    for (const auto& [g, n] : groups) {
      out += "," + prefix + g;
      out += std::string(n - 1, ',');
    }
    out += "\r\nFrame,Sub Frame";
    for (const auto& c : comps) out += "," + c;
    out += "\r\n,";
    for (const auto& u : units) out += "," + u;
    out += "\r\n";
  };
  const int nm = recording.num_markers();
  if (nm > 0) {
    std::vector<std::pair<std::string, std::size_t>> groups;
    std::vector<std::string> comps, units;
    for (const auto& l : recording.marker_labels) {
      groups.emplace_back(l, 3);
      comps.insert(comps.end(), {"X", "Y", "Z"});
      units.insert(units.end(), {"mm", "mm", "mm"});
    }
    header("Trajectories", groups, comps, units);
    for (int f = 0; f < nf; ++f) {
      out += std::to_string(recording.first_frame + f) + ",0";
      for (int m = 0; m < nm; ++m) {
        for (int k = 0; k < 3; ++k) {
          out += ',';
          if (recording.visible(f, m)) out += ShortestNumber(recording.positions_mm[static_cast<std::size_t>(f)](k, m));
        }
      }
      out += "\r\n";
    }
  }
  if (!recording.model_outputs.empty()) {
    if (nm > 0) out += "\r\n";
    std::vector<std::pair<std::string, std::size_t>> groups;
    std::vector<std::string> comps, units;
    for (const auto& ch : recording.model_outputs) {
      if (ch.components.empty()) throw InputError::At(file, "model output " + ch.name, "at least one component", "0");
      groups.emplace_back(ch.name, ch.components.size());
      comps.insert(comps.end(), ch.components.begin(), ch.components.end());
      units.insert(units.end(), ch.units.begin(), ch.units.end());
    }
    header("Model Outputs", groups, comps, units);
    for (int f = 0; f < nf; ++f) {
      out += std::to_string(recording.first_frame + f) + ",0";
      for (const auto& ch : recording.model_outputs) {
        for (Eigen::Index k = 0; k < ch.values.cols(); ++k) {
          out += ',';
          if (std::isfinite(ch.values(f, k))) out += ShortestNumber(ch.values(f, k));
        }
      }
      out += "\r\n";
    }
  }
  if (nm == 0 && recording.model_outputs.empty())
    throw InputError::At(file, "recording", "at least one marker or model output", "none");
  WriteFileAtomic(path, out);
}

}  // namespace handpose::io
