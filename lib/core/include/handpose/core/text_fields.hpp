// Small text helpers shared by the readers of text files (gaze exports, Leap JSON,
// annotations, ...): line splitting, delimited fields with double quotes, strict numbers.
#pragma once

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace handpose::text {

// File contents split into lines (LF or CRLF); a missing file is an IoError.
std::vector<std::string> ReadLines(const std::filesystem::path& path);
std::vector<std::string> SplitLines(std::string_view text);

// Fields of one delimited line; "..." quotes may hold the delimiter and "" escapes.
std::vector<std::string> SplitFields(std::string_view line, char delimiter);

std::string_view TrimView(std::string_view s);
std::string ToLower(std::string_view s);

// Whole-field numbers (surrounding blanks allowed); nullopt for anything else,
// including an empty field. ParseDouble accepts "nan"/"inf" (callers check finiteness).
std::optional<double> ParseDouble(std::string_view s);
std::optional<std::int64_t> ParseInt(std::string_view s);

// "line N" labels used in error messages (1-based).
std::string LineLabel(std::size_t zero_based_line);

// Header row -> column index.
class ColumnIndex {
 public:
  ColumnIndex() = default;
  explicit ColumnIndex(std::vector<std::string> names);
  std::optional<std::size_t> Find(std::string_view name) const;
  // First of several accepted spellings.
  std::optional<std::size_t> FindAny(std::initializer_list<std::string_view> names) const;
  const std::vector<std::string>& names() const { return names_; }
  std::string Joined() const;

 private:
  std::vector<std::string> names_;
};

}  // namespace handpose::text
