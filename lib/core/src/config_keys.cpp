#include "handpose/core/config_keys.hpp"

#include <fmt/format.h>

#include "handpose/core/error.hpp"
#include "handpose/core/input_limits.hpp"

namespace handpose {

std::size_t EditDistance(std::string_view a, std::string_view b) {
  std::vector<std::size_t> prev(b.size() + 1), cur(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) prev[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    cur[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j)
      cur[j] = std::min({prev[j] + 1, cur[j - 1] + 1, prev[j - 1] + (a[i - 1] == b[j - 1] ? 0 : 1)});
    std::swap(prev, cur);
  }
  return prev[b.size()];
}

void ThrowUnknownKey(const std::string& where, std::string_view key, const std::vector<std::string>& known,
                     std::int64_t line) {
  std::vector<std::string> notes;
  if (line > 0) notes.push_back(fmt::format("line {}", line));
  std::size_t best = 3;  // a hint only for a near miss
  std::string closest;
  for (const std::string& k : known) {
    const std::size_t d = EditDistance(key, k);
    if (d < best) {
      best = d;
      closest = k;
    }
  }
  if (!closest.empty()) notes.push_back(fmt::format("did you mean '{}'?", closest));
  if (!known.empty()) notes.push_back(fmt::format("known: {}", fmt::join(known, ", ")));
  // The key is file content: quoted with the bound every reader uses (a fuzzed 1,000-character
  // key made a 1,122-character message).
  throw ConfigError(fmt::format("{}: unknown key {}{}", where, input::Quote(key),
                                notes.empty() ? std::string() : " (" + fmt::format("{}", fmt::join(notes, "; ")) + ")"));
}

}  // namespace handpose
