// Synergy IK baselines: one PCB update (eqs. 4.7-4.10) against the update computed here by
// hand from central-difference fingertip Jacobians; fingertip error decreasing with
// iterations on the real 48-DOF model; Ceres LM reaching at least PCB's fingertip error;
// PCA synergies recovering the rank of the synthetic data.
#include <gtest/gtest.h>

#include "handpose/core/units.hpp"
#include "handpose/estimation/synergy_ik.hpp"
#include "synthetic_session.hpp"
#include "testing/testing.hpp"

namespace handpose::estimation {
namespace {
namespace HANDPOSE_TEST_FILE_ID {

class SynergyIk : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    model_ = new kinematics::HandModel(test::LoadHand(testing::SourceDir()));
    test::SyntheticOptions o;
    o.trials = 10;
    o.frames_per_trial = 30;
    train_ = new TrainingSet(test::MakeSyntheticSession(*model_, o));
    o.seed = 2;
    o.trials = 5;
    test_ = new TrainingSet(test::MakeSyntheticSession(*model_, o));
    synergies_ = new Synergies(Synergies::Fit(*train_, *model_));
  }
  static void TearDownTestSuite() {
    delete synergies_;
    delete test_;
    delete train_;
    delete model_;
  }
  // Mean distance (cm) of the touching fingertips from their IK targets.
  static double FingertipError(const SynergyIkBase& ik, const LabelledTouch& touch, const Eigen::VectorXd& pose) {
    kinematics::HandModelData data(*model_);
    kinematics::ForwardKinematics(*model_, pose, &data);
    Eigen::Matrix<double, 3, Eigen::Dynamic> targets;
    std::vector<int> fingers;
    ik.Targets(touch, &targets, &fingers);
    double sum = 0;
    for (std::size_t j = 0; j < fingers.size(); ++j)
      sum += (data.fingertip_world.row(fingers[j]).transpose() - targets.col(static_cast<Eigen::Index>(j))).norm();
    return sum / static_cast<double>(fingers.size());
  }
  static kinematics::HandModel* model_;
  static TrainingSet *train_, *test_;
  static Synergies* synergies_;
};
kinematics::HandModel* SynergyIk::model_ = nullptr;
TrainingSet* SynergyIk::train_ = nullptr;
TrainingSet* SynergyIk::test_ = nullptr;
Synergies* SynergyIk::synergies_ = nullptr;

TEST_F(SynergyIk, PrincipalComponentsRecoverTheSyntheticRank) {
  const Synergies& s = *synergies_;
  const auto na = static_cast<Eigen::Index>(s.angle_dofs.size());
  EXPECT_EQ(na, 45);  // 3 root rotations + 14 ball joints x 3
  EXPECT_LT((s.components.transpose() * s.components - Eigen::MatrixXd::Identity(na, na)).norm(), 1e-9);
  for (Eigen::Index i = 1; i < na; ++i) EXPECT_GE(s.variance[i - 1], s.variance[i]);
  // Angles = rest + 5 synergies, plus 3 independently moving root rotations: rank 8, up to
  // the clamping to joint limits (which bends some trajectories).
  EXPECT_GT(s.ExplainedVarianceRatio(8), 0.98);
  EXPECT_LT(s.ExplainedVarianceRatio(3), 0.99);
  // The synthetic wrist height puts the touching fingertips' mean z at 0.
  EXPECT_NEAR(s.contact_height_cm, 0.0, 1.0);
}

TEST_F(SynergyIk, OneUpdateMatchesHandComputation) {
  PcbIkOptions options;
  PcbIkEstimator pcb(*model_, *synergies_, *train_, options);
  const LabelledTouch touch = test_->touches[17];
  const int k = Synergies::ComponentsFor(touch.num_down());
  const Eigen::MatrixXd s = synergies_->components.leftCols(k);
  // Start: z = 0, t = leftmost contact + offset.
  const Eigen::Vector3d t0 = pcb.InitialTranslationCm(touch);
  Eigen::VectorXd q0(model_->num_dofs());
  pcb.ComposePose(Eigen::VectorXd::Zero(k), t0, q0);
  // Fingertips by FK and their Jacobian by central differences (independent of the
  // analytic Jacobian the solver uses).
  kinematics::HandModelData data(*model_);
  auto tips = [&](const Eigen::VectorXd& q) {
    kinematics::ForwardKinematics(*model_, q, &data);
    return Eigen::Matrix<double, 5, 3>(data.fingertip_world);
  };
  const Eigen::Matrix<double, 5, 3> tip0 = tips(q0);
  Eigen::VectorXd sigma_z = Eigen::VectorXd::Zero(k);
  Eigen::Vector3d delta_t_cm = Eigen::Vector3d::Zero();
  for (int f = 0; f < kFingers; ++f) {
    if (!touch.down(f)) continue;
    const Eigen::Vector3d target(touch.position_in(f, 0) * kCmPerInch, touch.position_in(f, 1) * kCmPerInch,
                                 synergies_->contact_height_cm);
    const Eigen::Vector3d force_m = (target - tip0.row(f).transpose()) / 100.0;
    // J_v = identity for the root translation: 0.1 * F (m) per finger, back in cm.
    delta_t_cm += 100.0 * 0.1 * force_m;
    for (int c = 0; c < k; ++c) {
      // d tip / d z_c = J_a S e_c, by differences along the synergy direction (m/rad).
      const double h = 1e-6;
      Eigen::VectorXd zp = Eigen::VectorXd::Zero(k), zm = Eigen::VectorXd::Zero(k);
      zp[c] = h;
      zm[c] = -h;
      Eigen::VectorXd qp(q0.size()), qm(q0.size());
      pcb.ComposePose(zp, t0, qp);
      pcb.ComposePose(zm, t0, qm);
      const Eigen::Vector3d d_tip_m = (tips(qp).row(f) - tips(qm).row(f)).transpose() / (2 * h) / 100.0;
      sigma_z[c] += d_tip_m.dot(force_m);
    }
  }
  Eigen::VectorXd expected(model_->num_dofs());
  pcb.ComposePose(25.0 * sigma_z, t0 + delta_t_cm, expected);
  Eigen::VectorXd got(model_->num_dofs());
  pcb.Solve(touch, 1, got);
  EXPECT_LT((got - expected).cwiseAbs().maxCoeff(), 1e-6) << (got - expected).transpose();
  EXPECT_GT((got - q0).norm(), 1e-3);  // the update really moved the pose
}

TEST_F(SynergyIk, FingertipErrorDecreasesWithIterations) {
  PcbIkEstimator pcb(*model_, *synergies_, *train_);
  double e0 = 0, e50 = 0, e100 = 0;
  int frames = 0;
  Eigen::VectorXd pose(model_->num_dofs());
  for (int row = 0; row < test_->size(); row += 7) {
    const LabelledTouch& touch = test_->touches[row];
    pcb.Solve(touch, 100, pose, [&](int it, const Eigen::VectorXd& q) {
      if (it == 0) e0 += FingertipError(pcb, touch, q);
      if (it == 50) e50 += FingertipError(pcb, touch, q);
      if (it == 100) e100 += FingertipError(pcb, touch, q);
    });
    ++frames;
  }
  e0 /= frames;
  e50 /= frames;
  e100 /= frames;
  // With the thesis's compliances the first updates can overshoot (the root rotation's
  // long lever arm makes 25/rad a large step); the error still falls over the iterations.
  EXPECT_LT(e50, e0);
  EXPECT_LT(e100, e50);
  EXPECT_LT(e100, 0.5 * e0) << e0 << " " << e50 << " " << e100;
}

TEST_F(SynergyIk, CeresReachesAtLeastPcbFingertipError) {
  PcbIkEstimator pcb(*model_, *synergies_, *train_);
  CeresIkEstimator ceres(*model_, *synergies_, *train_);
  Eigen::VectorXd a(model_->num_dofs()), b(model_->num_dofs());
  double pcb_err = 0, ceres_err = 0;
  int frames = 0;
  for (int row = 3; row < test_->size(); row += 11) {
    const LabelledTouch& touch = test_->touches[row];
    pcb.EstimateLabelled(touch, a);
    ceres.EstimateLabelled(touch, b);
    pcb_err += FingertipError(pcb, touch, a);
    ceres_err += FingertipError(ceres, touch, b);
    ++frames;
  }
  EXPECT_LE(ceres_err, pcb_err * 1.0001) << ceres_err / frames << " vs " << pcb_err / frames;
  EXPECT_LT(ceres_err / frames, 0.3);  // 3k residuals, 3k unknowns: (near) exact
}

TEST_F(SynergyIk, UnlabelledUsesFingertipNearestNeighbour) {
  PcbIkEstimator pcb(*model_, *synergies_, *train_);
  FingertipIndex index(*train_);
  const int row = 55;
  const auto contacts = ContactsOf(train_->touches[row], train_->contact_ids[row]);
  Eigen::VectorXd pose(model_->num_dofs());
  const LabelResult r = pcb.EstimateUnlabelled(contacts, pose);
  const LabelResult ref = index.Label(contacts);
  EXPECT_EQ(r.assignment, ref.assignment);
  EXPECT_NEAR(r.score, 0.0, 1e-12);  // a training frame matches itself
}

}  // namespace HANDPOSE_TEST_FILE_ID
}  // namespace
}  // namespace handpose::estimation
