#include "handpose/core/unique_names.hpp"

#include <string>
#include <unordered_set>
#include <vector>

#include <gtest/gtest.h>

namespace handpose {
namespace {
namespace HANDPOSE_TEST_FILE_ID {

// The rule by its definition, slowly: for each duplicate, try k = 2, 3, ... against every
// name already in the output.
std::vector<std::string> BruteForceUnique(const std::vector<std::string>& input) {
  std::vector<std::string> out;
  const auto taken = [&](const std::string& s) {
    for (const auto& o : out)
      if (o == s) return true;
    return false;
  };
  for (const std::string& name : input) {
    bool duplicate = false;
    for (const auto& o : out) duplicate = duplicate || o == name;
    if (!duplicate) {
      out.push_back(name);
      continue;
    }
    for (int k = 2;; ++k) {
      const std::string candidate = name + "_" + std::to_string(k);
      if (!taken(candidate)) {
        out.push_back(candidate);
        break;
      }
    }
  }
  return out;
}

TEST(UniqueNames, KeepsFirstOccurrencesAndNumbersTheRest) {
  std::vector<std::string> names = {"B", "B_2", "B", "B_2", "C", "B"};
  const UniqueNamesResult r = MakeNamesUnique(names);
  EXPECT_EQ(names, (std::vector<std::string>{"B", "B_2", "B_3", "B_2_2", "C", "B_4"}));
  EXPECT_EQ(r.renamed, 3);
}

TEST(UniqueNames, AgreesWithTheBruteForceRuleOnEveryShortList) {
  // Every list of length 5 over {"A", "A_2", "A_3", "B"}: 1,024 cases, the names that a
  // renaming produces among them.
  const std::vector<std::string> alphabet = {"A", "A_2", "A_3", "B"};
  for (int code = 0; code < 1024; ++code) {
    std::vector<std::string> names;
    for (int i = 0, c = code; i < 5; ++i, c /= 4) names.push_back(alphabet[c % 4]);
    const std::vector<std::string> expected = BruteForceUnique(names);
    std::vector<std::string> got = names;
    MakeNamesUnique(got);
    ASSERT_EQ(got, expected) << "case " << code;
    ASSERT_EQ(std::unordered_set<std::string>(got.begin(), got.end()).size(), got.size());
  }
}

TEST(UniqueNames, CostIsLinearForManyEqualNames) {
  // 20,400 equal C3D labels took 37 s when each renaming probed every earlier suffix
  // (n^2 / 2 = 2.1e8 lookups). Counted, not timed: at most two lookups per name, also
  // when the input already holds many of the suffixed names.
  const int n = 20400;
  std::vector<std::string> equal(n, "A");
  const UniqueNamesResult r = MakeNamesUnique(equal);
  EXPECT_EQ(r.renamed, n - 1);
  EXPECT_EQ(equal.back(), "A_" + std::to_string(n));
  EXPECT_LE(r.lookups, 2 * n);

  std::vector<std::string> taken;
  for (int k = 2; k <= n; ++k) taken.push_back("A_" + std::to_string(k));
  for (int i = 0; i < n; ++i) taken.push_back("A");
  const UniqueNamesResult r2 = MakeNamesUnique(taken);
  EXPECT_EQ(r2.renamed, n - 1);
  EXPECT_EQ(taken.back(), "A_" + std::to_string(2 * n - 1));
  EXPECT_LE(r2.lookups, 3 * static_cast<std::int64_t>(taken.size()));
}

}  // namespace HANDPOSE_TEST_FILE_ID
}  // namespace
}  // namespace handpose
