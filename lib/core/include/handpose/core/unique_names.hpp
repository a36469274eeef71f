// Making a list of names unique, as readers of files with user-typed labels (C3D point
// labels, say) must: two markers both called "LFIN" cannot both be looked up by name.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace handpose {

struct UniqueNamesResult {
  std::int64_t renamed = 0;  // entries that got a new name
  std::int64_t lookups = 0;  // set lookups made: linear in the input (tests check the cost)
};

// The first occurrence of a name keeps it; each later one becomes "NAME_k" with the
// smallest k >= 2 not taken by an earlier entry (as typed or renamed), in input order:
// {"B", "B_2", "B", "B_2"} -> {"B", "B_2", "B_3", "B_2_2"}. O(total length) time: a file
// of 20,000 equal labels must not take minutes.
UniqueNamesResult MakeNamesUnique(std::vector<std::string>& names);

}  // namespace handpose
