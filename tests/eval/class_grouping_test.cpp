// Task-experiment class handling (thesis §6.8.2): rare grasp classes are dropped, the rest are
// grouped by co-clustering a confusion matrix, and the grouping relabels the frames.
#include <algorithm>
#include <gtest/gtest.h>

#include "handpose/core/error.hpp"
#include "handpose/eval/class_grouping.hpp"
#include "synthetic_grasps.hpp"
#include "testing/testing.hpp"

namespace handpose::eval {
namespace {
namespace HANDPOSE_TEST_FILE_ID {

TEST(ClassGrouping, DropRareClassesRemovesTheirFramesOnly) {
  io::GraspSamples s = testing::SyntheticGrasps({.subjects = 2, .objects = 1, .classes = 3, .repeats = 1});
  // Class 2 has 2 trials x 12 frames = 24 frames; make class 3 rare by relabelling most of it as class 1.
  std::int64_t kept3 = 0;
  for (auto& l : s.label)
    if (l == 3 && kept3++ >= 5) l = 1;
  std::vector<std::string> dropped;
  const io::GraspSamples out = DropRareClasses(s, 10, &dropped);
  EXPECT_EQ(dropped, (std::vector<std::string>{"grasp3"}));
  EXPECT_EQ(out.class_names, (std::vector<std::string>{"idle", "grasp1", "grasp2"}));
  EXPECT_EQ(out.size(), s.size() - 5);
  io::ValidateGraspSamples(out);
  for (auto l : out.label) EXPECT_LT(l, 3);
  EXPECT_THROW(DropRareClasses(s, 1000), InputError);
}

TEST(ClassGrouping, GroupsFromAPlantedConfusionAndRelabel) {
  // Grasps 1,3 confuse each other, so do 2,4: two groups.
  Eigen::MatrixXd c(5, 5);
  c << 90, 2, 3, 1, 2,  //
      3, 30, 1, 25, 2,  //
      2, 1, 28, 2, 30,  //
      1, 27, 2, 31, 1,  //
      2, 2, 26, 1, 29;
  const std::vector<std::string> names = {"idle", "a", "b", "c", "d"};
  const ClassGrouping g = GroupClassesByConfusion(c, names, 2, 1);
  ASSERT_EQ(g.members.size(), 2u);
  EXPECT_EQ(g.members[0], (std::vector<std::string>{"a", "c"}));
  EXPECT_EQ(g.members[1], (std::vector<std::string>{"b", "d"}));
  testing::TempDir dir;
  WriteGrouping(dir / "g.json", g);
  const ClassGrouping back = ReadGrouping(dir / "g.json");
  EXPECT_EQ(back.members, g.members);
  EXPECT_EQ(back.group_names, g.group_names);

  io::GraspSamples s = testing::SyntheticGrasps({.subjects = 1, .objects = 1, .classes = 4, .repeats = 1});
  s.class_names = names;
  const io::GraspSamples grouped = ApplyGrouping(s, g);
  EXPECT_EQ(grouped.class_names, (std::vector<std::string>{"idle", "group1", "group2"}));
  for (std::size_t i = 0; i < s.label.size(); ++i) {
    const int want = s.label[i] == 0 ? 0 : (s.label[i] == 1 || s.label[i] == 3) ? 1 : 2;
    EXPECT_EQ(grouped.label[i], want);
  }
  ClassGrouping missing = g;
  missing.members[1].pop_back();
  EXPECT_THROW(ApplyGrouping(s, missing), InputError);

  // A first pass that never ranks a grasp (all-zero grasp block), or a class without a
  // row, is refused rather than grouped arbitrarily.
  Eigen::MatrixXd idle_only = Eigen::MatrixXd::Zero(5, 5);
  idle_only.col(0).setConstant(40);
  EXPECT_THROW(GroupClassesByConfusion(idle_only, names, 2, 1), InputError);
  Eigen::MatrixXd no_row = c;
  no_row.row(3).setZero();
  try {
    GroupClassesByConfusion(no_row, names, 2, 1);
    ADD_FAILURE() << "expected an InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("'c'"), std::string::npos) << e.what();
  }
}

TEST(DropClassesOfFewGroups, DropsClassesOfOneSubjectOnly) {
  // grasp3 only in subject s1 (its frames elsewhere made idle); grasp1, grasp2 in all three.
  io::GraspSamples s = testing::SyntheticGrasps({.subjects = 3, .objects = 1, .classes = 3});
  for (std::size_t i = 0; i < s.label.size(); ++i)
    if (s.label[i] == 3 && s.subject[i] != 0) s.label[i] = 0;
  std::vector<std::string> dropped;
  const io::GraspSamples o = DropClassesOfFewGroups(s, s.subject, 2, &dropped);
  EXPECT_EQ(dropped, (std::vector<std::string>{"grasp3"}));
  EXPECT_EQ(o.class_names, (std::vector<std::string>{"idle", "grasp1", "grasp2"}));
  std::int64_t kept = 0;
  for (const auto l : s.label) kept += l != 3;
  EXPECT_EQ(o.size(), kept);  // only grasp3's frames removed
  EXPECT_EQ(std::count(o.label.begin(), o.label.end(), 1), std::count(s.label.begin(), s.label.end(), 1));
  // With one group needed nothing is dropped; with four (more than there are) every class is.
  dropped.clear();
  EXPECT_EQ(DropClassesOfFewGroups(s, s.subject, 1, &dropped).num_classes(), 4);
  EXPECT_TRUE(dropped.empty());
  EXPECT_THROW(DropClassesOfFewGroups(s, s.subject, 4, nullptr), InputError);
}

}  // namespace HANDPOSE_TEST_FILE_ID
}  // namespace
}  // namespace handpose::eval
