#include "handpose/report/table.hpp"

#include <cmath>
#include <limits>

#include <fmt/format.h>

#include "handpose/core/atomic_file.hpp"

namespace handpose::report {
namespace {

bool ParseNumber(const std::string& cell, double* value) {
  if (cell.empty()) return false;
  std::size_t used = 0;
  try {
    *value = std::stod(cell, &used);
  } catch (...) {
    return false;
  }
  // Allow a trailing unit or percent sign ("12.3 %"), nothing else.
  while (used < cell.size() && (cell[used] == ' ' || cell[used] == '%')) ++used;
  return used == cell.size() && std::isfinite(*value);
}

std::string CsvQuote(const std::string& s) {
  if (s.find_first_of(",\"\n") == std::string::npos) return s;
  std::string q = "\"";
  for (char c : s) q += (c == '"') ? std::string("\"\"") : std::string(1, c);
  return q + "\"";
}

std::string LatexEscape(const std::string& s) {
  std::string out;
  for (char c : s) {
    switch (c) {
      case '&': case '%': case '$': case '#': case '_': case '{': case '}':
        out += '\\';
        out += c;
        break;
      case '~': out += "\\textasciitilde{}"; break;
      case '^': out += "\\textasciicircum{}"; break;
      case '\\': out += "\\textbackslash{}"; break;
      default: out += c;
    }
  }
  return out;
}

}  // namespace

void Table::AddRow(std::vector<std::string> cells) { rows.push_back(std::move(cells)); }

// Ties (equal as printed) are all bold: picking the first of equal cells would claim a winner
// the table's own digits cannot show.
void Table::BoldBestPerRow(int first_col, bool smaller_is_better) {
  bold.resize(rows.size());
  for (std::size_t r = 0; r < rows.size(); ++r) {
    bold[r].resize(rows[r].size(), false);
    bool found = false;
    double best_value = 0;
    for (std::size_t c = static_cast<std::size_t>(first_col); c < rows[r].size(); ++c) {
      double v;
      if (!ParseNumber(rows[r][c], &v)) continue;
      if (!found || (smaller_is_better ? v < best_value : v > best_value)) best_value = v;
      found = true;
    }
    if (!found) continue;
    for (std::size_t c = static_cast<std::size_t>(first_col); c < rows[r].size(); ++c) {
      double v;
      if (ParseNumber(rows[r][c], &v) && v == best_value) bold[r][c] = true;
    }
  }
}

void Table::BoldBestPerColumn(int col, bool smaller_is_better) {
  bold.resize(rows.size());
  const auto c = static_cast<std::size_t>(col);
  bool found = false;
  double best_value = 0;
  for (std::size_t r = 0; r < rows.size(); ++r) {
    bold[r].resize(rows[r].size(), false);
    double v;
    if (c >= rows[r].size() || !ParseNumber(rows[r][c], &v)) continue;
    if (!found || (smaller_is_better ? v < best_value : v > best_value)) best_value = v;
    found = true;
  }
  if (!found) return;
  for (std::size_t r = 0; r < rows.size(); ++r) {
    double v;
    if (c < rows[r].size() && ParseNumber(rows[r][c], &v) && v == best_value) bold[r][c] = true;
  }
}

static bool IsBold(const Table& t, std::size_t r, std::size_t c) {
  return r < t.bold.size() && c < t.bold[r].size() && t.bold[r][c];
}

std::string Table::ToMarkdown() const {
  std::string s;
  if (!caption.empty()) s += caption + "\n\n";
  s += "|";
  for (const auto& h : header) s += " " + h + " |";
  s += "\n|";
  for (std::size_t c = 0; c < header.size(); ++c) s += c == 0 ? "---|" : "---:|";
  s += "\n";
  for (std::size_t r = 0; r < rows.size(); ++r) {
    s += "|";
    for (std::size_t c = 0; c < rows[r].size(); ++c)
      s += " " + (IsBold(*this, r, c) ? "**" + rows[r][c] + "**" : rows[r][c]) + " |";
    s += "\n";
  }
  return s;
}

std::string Table::ToCsv() const {
  std::string s;
  auto line = [&](const std::vector<std::string>& cells) {
    for (std::size_t c = 0; c < cells.size(); ++c) s += (c ? "," : "") + CsvQuote(cells[c]);
    s += "\n";
  };
  line(header);
  for (const auto& row : rows) line(row);
  return s;
}

std::string Table::ToLatex() const {
  std::string cols = "l";
  for (std::size_t c = 1; c < header.size(); ++c) cols += "r";
  std::string s = "\\begin{table}[t]\n\\centering\n\\begin{tabular}{" + cols + "}\n\\toprule\n";
  for (std::size_t c = 0; c < header.size(); ++c) s += (c ? " & " : "") + LatexEscape(header[c]);
  s += " \\\\\n\\midrule\n";
  for (std::size_t r = 0; r < rows.size(); ++r) {
    for (std::size_t c = 0; c < rows[r].size(); ++c) {
      const std::string cell = LatexEscape(rows[r][c]);
      s += (c ? " & " : "") + (IsBold(*this, r, c) ? "\\textbf{" + cell + "}" : cell);
    }
    s += " \\\\\n";
  }
  s += "\\bottomrule\n\\end{tabular}\n";
  if (!caption.empty()) s += "\\caption{" + LatexEscape(caption) + "}\n";
  if (!label.empty()) s += "\\label{" + label + "}\n";
  s += "\\end{table}\n";
  return s;
}

std::vector<std::filesystem::path> WriteTable(const Table& table, const std::filesystem::path& dir,
                                              const std::string& stem) {
  std::vector<std::filesystem::path> paths{dir / (stem + ".md"), dir / (stem + ".csv"), dir / (stem + ".tex")};
  WriteFileAtomic(paths[0], table.ToMarkdown());
  WriteFileAtomic(paths[1], table.ToCsv());
  WriteFileAtomic(paths[2], table.ToLatex());
  return paths;
}

std::string FormatNumber(double value, int decimals) {
  if (!std::isfinite(value)) return "n/a";
  return fmt::format("{:.{}f}", value, decimals);
}

}  // namespace handpose::report
