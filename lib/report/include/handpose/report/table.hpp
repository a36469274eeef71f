// Paper-ready tables: one Table rendered as Markdown, CSV and LaTeX (booktabs),
// with optional bold cells (e.g. the best method per row, as in Tables 6.2-6.5).
#pragma once

#include <filesystem>
#include <string>
#include <vector>

namespace handpose::report {

struct Table {
  std::string caption;                          // Markdown paragraph / LaTeX \caption
  std::string label;                            // LaTeX \label, e.g. "tab:estimation-4.1a"
  std::vector<std::string> header;
  std::vector<std::vector<std::string>> rows;   // already formatted cells
  std::vector<std::vector<bool>> bold;          // same shape as rows, or empty

  void AddRow(std::vector<std::string> cells);
  // Marks the cells with the smallest (or largest) numeric value of each row in
  // columns [first_col, end) as bold (all of them when several tie as printed);
  // non-numeric cells are ignored.
  void BoldBestPerRow(int first_col, bool smaller_is_better = true);
  void BoldBestPerColumn(int col, bool smaller_is_better = true);

  std::string ToMarkdown() const;
  std::string ToCsv() const;     // RFC 4180 quoting, no bold markers
  std::string ToLatex() const;   // tabular with booktabs rules; escapes LaTeX specials
};

// Writes DIR/STEM.md, .csv and .tex atomically; returns the three paths.
std::vector<std::filesystem::path> WriteTable(const Table& table, const std::filesystem::path& dir,
                                              const std::string& stem);

// Fixed-point formatting used by every table ("%.*f"; NaN prints as "n/a").
std::string FormatNumber(double value, int decimals);

}  // namespace handpose::report
