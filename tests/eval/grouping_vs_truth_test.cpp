// experiments/tools/grouping-vs-truth.py (the task experiment's evaluation of the found groups
// against the simulator's families): its contingency table and adjusted Rand index, the ARI
// checked against sklearn.metrics.adjusted_rand_score on the same labels.
#include <cstdlib>
#include <regex>

#include <gtest/gtest.h>

#include "handpose/eval/class_grouping.hpp"
#include "handpose/io/h5_file.hpp"
#include "testing/testing.hpp"

namespace handpose::eval {
namespace {
namespace HANDPOSE_TEST_FILE_ID {

TEST(GroupingVsTruth, ContingencyAndAdjustedRandIndexMatchSklearn) {
  HANDPOSE_REQUIRE_PYTHON_MODULE("h5py");
  HANDPOSE_REQUIRE_PYTHON_MODULE("sklearn");
  testing::TempDir dir;
  // Seven variants in three families; the found grouping mixes one of them up.
  {
    io::H5Writer w(dir / "truth.h5", "handpose.grasp_truth", 1);
    w.WriteStrings("classes/name", {"a1", "a2", "a3", "b1", "b2", "c1", "c2", "unused"});
    w.WriteStrings("classes/group", {"A", "A", "A", "B", "B", "C", "C", "C"});
    w.Commit();
  }
  ClassGrouping g;
  g.group_names = {"group1", "group2", "group3"};
  g.members = {{"a1", "a2", "b1"}, {"a3", "b2"}, {"c1", "c2"}};
  WriteGrouping(dir / "grouping.json", g);

  const std::string script = (testing::SourceDir() / "experiments" / "tools" / "grouping-vs-truth.py").string();
  const auto r = testing::RunProcess({testing::DebianPython(), script, (dir / "grouping.json").string(), (dir / "truth.h5").string()});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  // Rows: found groups; columns: families A, B, C in sorted order.
  EXPECT_NE(r.out.find("| group1 | 2 | 1 | 0 | a1, a2, b1 |"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("| group2 | 1 | 1 | 0 | a3, b2 |"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("| group3 | 0 | 0 | 2 | c1, c2 |"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("Purity 0.714"), std::string::npos) << r.out;  // (2 + 1 + 2) / 7

  std::smatch m;
  ASSERT_TRUE(std::regex_search(r.out, m, std::regex(R"(index (-?[0-9.]+) \(1 = )"))) << r.out;
  const double ours = std::stod(m[1].str());
  const auto ref = testing::RunProcess(
      {testing::DebianPython(), "-c",
       "from sklearn.metrics import adjusted_rand_score as a; print(repr(a([0,0,0,1,1,2,2],[0,0,1,0,1,2,2])))"});
  ASSERT_EQ(ref.exit_code, 0) << ref.err;
  EXPECT_NEAR(ours, std::stod(ref.out), 5.01e-4);  // printed with 3 decimals (0.2125 -> 0.213)

  const auto bad = testing::RunProcess({testing::DebianPython(), script, (dir / "grouping.json").string()});
  EXPECT_NE(bad.exit_code, 0);
}

}  // namespace HANDPOSE_TEST_FILE_ID
}  // namespace
}  // namespace handpose::eval
