// Feature counts and order of the encodings, checked by evaluating each named monomial
// independently; touch-frame preprocessing (leftmost origin, lifted value) and assignments.
#include <map>
#include <set>
#include <sstream>

#include <gtest/gtest.h>

#include "handpose/core/error.hpp"
#include "handpose/core/rng.hpp"
#include "handpose/estimation/encoding.hpp"
#include "handpose/estimation/touch.hpp"

namespace handpose::estimation {
namespace {
namespace HANDPOSE_TEST_FILE_ID {

TEST(Encoding, FeatureCountsMatchThesis) {
  EXPECT_EQ(NumFeatures(Encoding::kLinear), 16);
  EXPECT_EQ(NumFeatures(Encoding::kQuadratic), 136);  // 1 + 15 + 120 (eq. 4.2)
  EXPECT_EQ(NumFeatures(Encoding::kCubic), 816);
  EXPECT_EQ(NumFeatures(Encoding::kQuadratic, 3), 10);
  for (Encoding e : {Encoding::kLinear, Encoding::kQuadratic, Encoding::kCubic})
    EXPECT_EQ(static_cast<int>(FeatureNames(e).size()), NumFeatures(e));
}

TEST(Encoding, FeatureOrderIsDocumented) {
  const auto names = FeatureNames(Encoding::kCubic);
  EXPECT_EQ(names[0], "1");
  EXPECT_EQ(names[1], "x1");
  EXPECT_EQ(names[2], "y1");
  EXPECT_EQ(names[10], "y5");
  EXPECT_EQ(names[11], "s1");
  EXPECT_EQ(names[15], "s5");
  EXPECT_EQ(names[16], "x1*x1");
  EXPECT_EQ(names[17], "x1*y1");
  EXPECT_EQ(names[135], "s5*s5");
  EXPECT_EQ(names[136], "x1*x1*x1");
  EXPECT_EQ(names[815], "s5*s5*s5");
  const std::set<std::string> unique(names.begin(), names.end());
  EXPECT_EQ(unique.size(), names.size());
}

// Each feature value equals the product of the variables its name lists.
TEST(Encoding, ExpandFeaturesMatchesNamedMonomials) {
  Rng rng(3);
  Eigen::VectorXd u(15);
  for (int i = 0; i < 15; ++i) u[i] = rng.Uniform(-2, 3);
  std::map<std::string, double> value;
  for (int i = 0; i < 15; ++i) value[FeatureNames(Encoding::kLinear)[i + 1]] = u[i];
  for (Encoding e : {Encoding::kLinear, Encoding::kQuadratic, Encoding::kCubic}) {
    Eigen::VectorXd phi(NumFeatures(e));
    ExpandFeatures(e, u, phi);
    const auto names = FeatureNames(e);
    for (std::size_t k = 0; k < names.size(); ++k) {
      double expected = 1.0;
      if (names[k] != "1") {
        std::stringstream ss(names[k]);
        std::string token;
        while (std::getline(ss, token, '*')) expected *= value.at(token);
      }
      EXPECT_DOUBLE_EQ(phi[static_cast<Eigen::Index>(k)], expected) << names[k];
    }
  }
  Eigen::VectorXd wrong(10);
  EXPECT_THROW(ExpandFeatures(Encoding::kQuadratic, u, wrong), Error);
  EXPECT_THROW(ParseEncoding("quartic"), ConfigError);
  EXPECT_EQ(ParseEncoding("cubic"), Encoding::kCubic);
}

TEST(Touch, InputIsRelativeToLeftmostContactWithLiftedValue) {
  LabelledTouch t;
  t.position_in << 3.0, 4.0,  //
      5.0, 1.0,               //
      0, 0,                   // middle lifted
      2.5, 2.0,               // ring: leftmost
      9, 9;                   // little lifted
  t.down_mask = 0b01011;
  EXPECT_EQ(LeftmostFinger(t), 3);
  Eigen::VectorXd u(15);
  const Eigen::Vector2d origin = BuildInput(t, -1.0, u);
  EXPECT_EQ(origin, Eigen::Vector2d(2.5, 2.0));
  Eigen::VectorXd expected(15);
  expected << 0.5, 2.0, 2.5, -1.0, -1, -1, 0, 0, -1, -1, 1, 1, 0, 1, 0;
  EXPECT_EQ(u, expected);
  Eigen::VectorXd p(10);
  BuildFingertipVector(t, -10000, p);
  EXPECT_EQ(p[4], -10000);
  EXPECT_EQ(p[0], 0.5);
  LabelledTouch none;
  EXPECT_THROW(BuildInput(none, -1, u), InputError);
}

TEST(Touch, AssignmentsAreAllInjectiveMaps) {
  const int expected[] = {0, 5, 20, 60, 120, 120};
  for (int k = 1; k <= 5; ++k) {
    const auto& all = AllAssignments(k);
    EXPECT_EQ(static_cast<int>(all.size()), expected[k]);
    std::set<Assignment> unique(all.begin(), all.end());
    EXPECT_EQ(unique.size(), all.size());
    for (const auto& a : all) {
      std::set<int> fingers;
      for (int c = 0; c < k; ++c) fingers.insert(a[c]);
      EXPECT_EQ(static_cast<int>(fingers.size()), k);
      for (int c = k; c < 5; ++c) EXPECT_EQ(a[c], -1);
    }
  }
  EXPECT_THROW(AllAssignments(0), InputError);
  EXPECT_THROW(AllAssignments(6), InputError);
}

TEST(Touch, ApplyAssignmentInvertsContactsOf) {
  LabelledTouch t;
  t.position_in << 1, 2, 3, 4, 5, 6, 7, 8, 9, 10;
  t.down_mask = 0b10110;
  const auto contacts = ContactsOf(t, {10, 11, 12, 13, 14});
  ASSERT_EQ(contacts.size(), 3u);
  EXPECT_EQ(contacts[0].id, 11);
  const LabelledTouch back = ApplyAssignment(contacts, {1, 2, 4, -1, -1});
  EXPECT_EQ(back.down_mask, t.down_mask);
  for (int f : {1, 2, 4}) EXPECT_EQ(back.position_in.row(f), t.position_in.row(f));
}

}  // namespace HANDPOSE_TEST_FILE_ID
}  // namespace
}  // namespace handpose::estimation
