#include "handpose/core/unique_names.hpp"

#include <unordered_map>
#include <unordered_set>

namespace handpose {

UniqueNamesResult MakeNamesUnique(std::vector<std::string>& names) {
  UniqueNamesResult result;
  std::unordered_set<std::string> seen;
  seen.reserve(names.size() * 2);
  // The next suffix to try per base name: every failed probe hits a distinct existing
  // "base_k", and the counter never goes back, so all renamings of one base together
  // cost O(duplicates + names taken), not O(duplicates^2).
  std::unordered_map<std::string, std::int64_t> next_suffix;
  for (std::string& name : names) {
    ++result.lookups;
    if (seen.insert(name).second) continue;
    std::int64_t& k = next_suffix.try_emplace(name, 2).first->second;
    std::string candidate = name + "_" + std::to_string(k);
    while (++result.lookups, seen.count(candidate)) candidate = name + "_" + std::to_string(++k);
    ++k;
    name = std::move(candidate);
    seen.insert(name);
    ++result.renamed;
  }
  return result;
}

}  // namespace handpose
