#include <fmt/format.h>

#include <algorithm>
#include <cctype>
#include <charconv>

#include "handpose/core/text_fields.hpp"
#include "handpose/core/atomic_file.hpp"
#include "handpose/core/input_limits.hpp"

namespace handpose::text {

std::vector<std::string> SplitLines(std::string_view text) {
  std::vector<std::string> lines;
  std::size_t start = 0;
  while (start < text.size()) {
    auto end = text.find('\n', start);
    if (end == std::string_view::npos) end = text.size();
    std::string_view line = text.substr(start, end - start);
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    lines.emplace_back(line);
    start = end + 1;
  }
  return lines;
}

std::vector<std::string> ReadLines(const std::filesystem::path& path) {
  return SplitLines(ReadFile(path));
}

std::vector<std::string> SplitFields(std::string_view line, char delimiter) {
  std::vector<std::string> fields;
  std::string cur;
  bool quoted = false;
  for (std::size_t i = 0; i < line.size(); ++i) {
    const char c = line[i];
    if (quoted) {
      if (c == '"') {
        if (i + 1 < line.size() && line[i + 1] == '"') {
          cur.push_back('"');
          ++i;
        } else {
          quoted = false;
        }
      } else {
        cur.push_back(c);
      }
    } else if (c == '"' && cur.empty()) {
      quoted = true;
    } else if (c == delimiter) {
      fields.push_back(std::move(cur));
      cur.clear();
    } else {
      cur.push_back(c);
    }
  }
  fields.push_back(std::move(cur));
  return fields;
}

std::string_view TrimView(std::string_view s) {
  while (!s.empty() && std::isspace(static_cast<unsigned char>(s.front()))) s.remove_prefix(1);
  while (!s.empty() && std::isspace(static_cast<unsigned char>(s.back()))) s.remove_suffix(1);
  return s;
}

std::string ToLower(std::string_view s) {
  std::string out(s);
  std::transform(out.begin(), out.end(), out.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return out;
}

std::optional<double> ParseDouble(std::string_view s) {
  s = TrimView(s);
  if (s.empty()) return std::nullopt;
  if (s.front() == '+') s.remove_prefix(1);
  double v = 0;
  const auto [ptr, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
  if (ec != std::errc() || ptr != s.data() + s.size()) return std::nullopt;
  return v;
}

std::optional<std::int64_t> ParseInt(std::string_view s) {
  s = TrimView(s);
  if (s.empty()) return std::nullopt;
  if (s.front() == '+') s.remove_prefix(1);
  std::int64_t v = 0;
  const auto [ptr, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
  if (ec != std::errc() || ptr != s.data() + s.size()) return std::nullopt;
  return v;
}

std::string LineLabel(std::size_t zero_based_line) { return fmt::format("line {}", zero_based_line + 1); }

ColumnIndex::ColumnIndex(std::vector<std::string> names) : names_(std::move(names)) {
  for (auto& n : names_) n = std::string(TrimView(n));
}

std::optional<std::size_t> ColumnIndex::Find(std::string_view name) const {
  for (std::size_t i = 0; i < names_.size(); ++i) {
    if (names_[i] == name) return i;
  }
  return std::nullopt;
}

std::optional<std::size_t> ColumnIndex::FindAny(std::initializer_list<std::string_view> names) const {
  for (const auto n : names) {
    if (auto i = Find(n)) return i;
  }
  return std::nullopt;
}

// The header row is file content, possibly of an unrelated file named by
// mistake (or on purpose): a row without a single delimiter is not a header
// row and is not echoed at all; a real one is cut to kMaxQuotedChars.
std::string ColumnIndex::Joined() const {
  if (names_.size() < 2)
    return fmt::format("one field of {} bytes, no delimiter", names_.empty() ? 0 : names_[0].size());
  return input::Cut(fmt::format("{}", fmt::join(names_, ",")));
}

}  // namespace handpose::text
