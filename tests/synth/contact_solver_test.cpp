// The contact solver checked through an independent forward-kinematics call:
// contact fingertips on the plane at their targets, lifted ones clear, joint
// limits kept, and a goal-free hover returns the prior unchanged.
#include <chrono>
#include <cmath>

#include <gtest/gtest.h>

#include "handpose/core/error.hpp"
#include "handpose/core/rng.hpp"
#include "handpose/core/units.hpp"
#include "handpose/kinematics/forward_kinematics.hpp"
#include "handpose/synth/contact_solver.hpp"
#include "handpose/synth/estimation.hpp"
#include "handpose/synth/synergies.hpp"

namespace handpose::synth {
namespace {
namespace HANDPOSE_TEST_FILE_ID {

using kinematics::kNumFingers;

// Right hand palm down over the tablet, fingers away from the user (-y), as the
// simulator holds it; written out here rather than taken from the simulator.
Eigen::Vector3d RootAngles(double pitch) {
  Eigen::Matrix3d base;
  base << 0, -1, 0, -1, 0, 0, 0, 0, -1;
  const Eigen::Matrix3d r = base * Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitY()).toRotationMatrix();
  return {std::atan2(r(1, 0), r(0, 0)), std::asin(-r(2, 0)), std::atan2(r(2, 1), r(2, 2))};
}

class ContactSolverTest : public ::testing::Test {
 protected:
  ContactSolverTest()
      : model_(kinematics::HandModel::FromToml(DefaultHandModelPath())), syn_(SynergyModel::ForHand(model_)),
        data_(model_) {}

  Eigen::VectorXd Prior(Rng* rng, double wrist_height_cm) {
    Eigen::VectorXd c(static_cast<Eigen::Index>(syn_.synergies().size()));
    for (Eigen::Index k = 0; k < c.size(); ++k) c[k] = rng->Normal();
    Eigen::VectorXd q = syn_.FingerPose(c, Eigen::VectorXd::Zero(model_.num_dofs()));
    q.head<3>() = Eigen::Vector3d(10.0, 22.0, -wrist_height_cm);
    q.segment<3>(3) = RootAngles(20.0 * kRadPerDeg);
    model_.ClampToLimits(q);
    return q;
  }

  kinematics::HandModel model_;
  SynergyModel syn_;
  kinematics::HandModelData data_;
};

TEST_F(ContactSolverTest, ContactsOnThePlaneLiftedClearLimitsKept) {
  ContactSolver solver(model_, syn_.prior_sd());
  Rng rng(11);
  int iterations = 0;
  const auto start = std::chrono::steady_clock::now();
  for (int trial = 1; trial < 32; ++trial) {
    const unsigned mask = static_cast<unsigned>(trial);
    // Wrist at the height that puts the contact tips' mean on the plane (as the
    // simulator places it), then targets up to 5 mm off the prior's tips.
    Eigen::VectorXd prior = Prior(&rng, 0.0);
    kinematics::ForwardKinematics(model_, prior, &data_);
    double mean_z = 0.0;
    for (int f = 0; f < kNumFingers; ++f)
      if ((mask >> f) & 1u) mean_z += data_.fingertip_world(f, 2) / __builtin_popcount(mask);
    prior[2] = -mean_z;
    kinematics::ForwardKinematics(model_, prior, &data_);
    TipTargets targets;
    for (int f = 0; f < kNumFingers; ++f) {
      if ((mask >> f) & 1u) {
        targets.goal[f] = TipGoal::kContact;
        // Somewhere near where the prior puts the tip, as a gesture would move it.
        targets.target_cm[f] = Eigen::Vector3d(data_.fingertip_world(f, 0) + rng.Uniform(-0.5, 0.5),
                                               data_.fingertip_world(f, 1) + rng.Uniform(-0.5, 0.5), 0.0);
      } else {
        targets.goal[f] = TipGoal::kFree;
      }
    }
    Eigen::VectorXd q = prior;
    const SolveReport report = solver.Solve(prior, targets, &q);
    iterations += report.iterations;
    ASSERT_TRUE(model_.IsWithinLimits(q, 1e-9)) << "mask " << mask;
    kinematics::ForwardKinematics(model_, q, &data_);
    for (int f = 0; f < kNumFingers; ++f) {
      const Eigen::Vector3d tip = data_.fingertip_world.row(f).transpose();
      if ((mask >> f) & 1u) {
        EXPECT_LT((tip - targets.target_cm[f]).norm(), 0.005) << "mask " << mask << " finger " << f;
      } else {
        EXPECT_GE(-tip.z(), 1.0) << "mask " << mask << " lifted finger " << f;
      }
    }
    for (int j = 1; j < model_.num_joints(); ++j) {
      EXPECT_GE(-data_.joint_world[static_cast<std::size_t>(j)].translation().z(), 0.45) << "joint " << j;
    }
  }
  const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  std::printf("31 solves: %.1f iterations on average, %.2f ms per solve\n", iterations / 31.0, ms / 31.0);
}

TEST_F(ContactSolverTest, HoverWithoutActiveGoalsReturnsThePrior) {
  ContactSolver solver(model_, syn_.prior_sd());
  Rng rng(5);
  const Eigen::VectorXd prior = Prior(&rng, 25.0);  // high above the tablet
  TipTargets targets;
  targets.goal.fill(TipGoal::kFree);
  Eigen::VectorXd q = Eigen::VectorXd::Zero(model_.num_dofs());
  const SolveReport report = solver.Solve(prior, targets, &q);
  EXPECT_TRUE(report.shortcut);
  EXPECT_LT((q - prior).cwiseAbs().maxCoeff(), 1e-12);
}

TEST_F(ContactSolverTest, HeightGoalIsMet) {
  ContactSolver solver(model_, syn_.prior_sd());
  Rng rng(8);
  const Eigen::VectorXd prior = Prior(&rng, 8.0);
  TipTargets targets;
  targets.goal.fill(TipGoal::kFree);
  targets.goal[1] = TipGoal::kHeight;
  targets.target_cm[1] = Eigen::Vector3d(0, 0, 0.6);
  targets.goal[2] = TipGoal::kContactZ;
  Eigen::VectorXd q = prior;
  solver.Solve(prior, targets, &q);
  kinematics::ForwardKinematics(model_, q, &data_);
  EXPECT_NEAR(-data_.fingertip_world(1, 2), 0.6, 1e-3);
  EXPECT_NEAR(data_.fingertip_world(2, 2), 0.0, 1e-3);
}

TEST_F(ContactSolverTest, RejectsBadPriorSd) {
  Eigen::VectorXd sd = syn_.prior_sd();
  sd[7] = 0.0;
  EXPECT_THROW(ContactSolver(model_, sd), ConfigError);
}

}  // namespace HANDPOSE_TEST_FILE_ID
}  // namespace
}  // namespace handpose::synth
