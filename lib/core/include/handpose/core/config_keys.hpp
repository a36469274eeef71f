// Config files are strict: a key the reader does not know is a typo, and ignoring it would
// run with the default instead (docs/conventions.md). Every TOML reader (descriptors,
// configs, hand models, marker maps, CLI config files) reports an unknown key through
// these two functions, so the check and the message are the same everywhere:
//   "FILE: TABLE: unknown key 'KEY' (line N; did you mean 'K'?; known: a, b, c)"
#pragma once

#include <algorithm>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

namespace handpose {

// Throws ConfigError naming `where` (file and table), the key, its line (when > 0), the
// closest known key (edit distance < 3) and the known keys.
[[noreturn]] void ThrowUnknownKey(const std::string& where, std::string_view key, const std::vector<std::string>& known,
                                  std::int64_t line = 0);

// The first key of `table` not in `known`, if any, through ThrowUnknownKey. `Table` is a
// toml::table (a template, so that core does not include toml++).
template <class Table>
void RejectUnknownKeys(const Table& table, const std::vector<std::string>& known, const std::string& where) {
  for (const auto& [key, value] : table)
    if (std::find(known.begin(), known.end(), key.str()) == known.end())
      ThrowUnknownKey(where, key.str(), known, static_cast<std::int64_t>(value.source().begin.line));
}

// Levenshtein distance, for "did you mean" hints.
std::size_t EditDistance(std::string_view a, std::string_view b);

}  // namespace handpose
