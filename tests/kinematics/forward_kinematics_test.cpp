// Forward kinematics against hand-computed positions and an independent Python
// implementation; analytic Jacobians against central finite differences; no
// allocation per call.
#include "handpose/kinematics/forward_kinematics.hpp"

#include <atomic>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <new>
#include <numbers>
#include <sstream>
#include <string>

#include <gtest/gtest.h>

#include "testing/counting_allocator.hpp"

#include "handpose/core/error.hpp"
#include "handpose/core/rng.hpp"
#include "handpose/kinematics/internal/fast_sincos.hpp"
#include "testing/testing.hpp"

namespace handpose::kinematics {
namespace {
namespace HANDPOSE_TEST_FILE_ID {

using ::handpose::testing::SourceDir;
constexpr double kDeg = std::numbers::pi / 180.0;

std::filesystem::path ConfigPath(const std::string& name) { return SourceDir() / "configs" / "hand" / name; }

Eigen::Vector3d Tip(const HandModelData& data, Finger f) {
  return data.fingertip_world.row(static_cast<int>(f)).transpose();
}
Eigen::Vector3d MarkerAt(const HandModel& model, const HandModelData& data, const std::string& name) {
  return data.marker_world.row(model.MarkerIndex(name)).transpose();
}

// Positions at the zero pose, summed by hand from the offsets in default-48dof.toml.
TEST(ForwardKinematics, ZeroPoseMatchesHandComputedOffsets) {
  const HandModel model = HandModel::FromToml(ConfigPath("default-48dof.toml"));
  HandModelData data(model);
  ForwardKinematics(model, Pose::Zero(model.num_dofs()), &data);
  const double tol = 1e-12;

  // Middle finger: straight along +x; 8.23 + 5.12 + 3.15 + 2.00 = hand length 18.5.
  EXPECT_TRUE(Tip(data, Finger::kMiddle).isApprox(Eigen::Vector3d(18.5, 0, 0), tol)) << Tip(data, Finger::kMiddle);
  // Index: splayed 6 deg about z; 4.90 + 2.65 + 1.79 = 9.34 beyond the MCP.
  const Eigen::Vector3d index(7.95 + 9.34 * std::cos(6 * kDeg), 2.4 + 9.34 * std::sin(6 * kDeg), 0.0);
  EXPECT_TRUE(Tip(data, Finger::kIndex).isApprox(index, tol));
  // Ring -6 deg, 4.79 + 3.05 + 1.98 = 9.82.
  const Eigen::Vector3d ring(7.75 + 9.82 * std::cos(6 * kDeg), -1.95 - 9.82 * std::sin(6 * kDeg), 0.0);
  EXPECT_TRUE(Tip(data, Finger::kRing).isApprox(ring, tol));
  // Little -12 deg, 3.81 + 2.16 (fixed DIP) + 1.72 = 7.69.
  const Eigen::Vector3d little(7.0 + 7.69 * std::cos(12 * kDeg), -3.75 - 7.69 * std::sin(12 * kDeg), 0.0);
  EXPECT_TRUE(Tip(data, Finger::kLittle).isApprox(little, tol));
  // Thumb: rest Rz(35) Ry(10) Rx(-60); the chain lies on the rotated x axis:
  // R x = (cos35 cos10, sin35 cos10, -sin10); 4.64 + 3.63 + 2.92 = 11.19.
  const double c35 = std::cos(35 * kDeg), s35 = std::sin(35 * kDeg);
  const double c10 = std::cos(10 * kDeg), s10 = std::sin(10 * kDeg);
  const Eigen::Vector3d cmc(1.9, 1.8, -1.2);
  const Eigen::Vector3d rx_axis(c35 * c10, s35 * c10, -s10);
  EXPECT_TRUE(Tip(data, Finger::kThumb).isApprox(cmc + 11.19 * rx_axis, tol));
  // Thumb nail marker at (10.59, 0, 0.5) in the IP frame. R z: Rx(-60) z = (0, sin60, cos60);
  // Ry(10) (0, a, b) = (s10 b, a, c10 b); Rz(35) (u, v, w) = (c35 u - s35 v, s35 u + c35 v, w).
  const double a = std::sin(60 * kDeg), b = std::cos(60 * kDeg);
  const Eigen::Vector3d rz_axis(c35 * s10 * b - s35 * a, s35 * s10 * b + c35 * a, c10 * b);
  EXPECT_TRUE(MarkerAt(model, data, "thumb_tip").isApprox(cmc + 10.59 * rx_axis + 0.5 * rz_axis, tol));
  // Palm markers are plain offsets in the hand frame, which is the world at the zero pose.
  EXPECT_TRUE(MarkerAt(model, data, "wrist_radial").isApprox(Eigen::Vector3d(0.0, 2.8, 0.3), tol));
  EXPECT_TRUE(MarkerAt(model, data, "hand_back").isApprox(Eigen::Vector3d(4.0, -0.8, 1.6), tol));
  // Index nail marker: (4.90 + 2.65 + 1.29, 0, 0.5) rotated 6 deg about z.
  const Eigen::Vector3d index_nail(7.95 + 8.84 * std::cos(6 * kDeg), 2.4 + 8.84 * std::sin(6 * kDeg), 0.5);
  EXPECT_TRUE(MarkerAt(model, data, "index_tip").isApprox(index_nail, tol));
  EXPECT_TRUE(MarkerAt(model, data, "little_tip")
                  .isApprox(Eigen::Vector3d(7.0 + 7.19 * std::cos(12 * kDeg), -3.75 - 7.19 * std::sin(12 * kDeg), 0.5), tol));
  // Joint frames: the middle PIP sits 8.23 + 5.12 along x with the hand's orientation.
  const Eigen::Isometry3d& pip = data.joint_world[model.JointIndex("middle_pip")];
  EXPECT_TRUE(pip.translation().isApprox(Eigen::Vector3d(13.35, 0, 0), tol));
  EXPECT_TRUE(pip.linear().isIdentity(tol));
}

TEST(ForwardKinematics, RootAndFlexionConventions) {
  const HandModel model = HandModel::FromToml(ConfigPath("default-48dof.toml"));
  HandModelData data(model);
  Pose q = Pose::Zero(model.num_dofs());
  // Translation is in world cm; yaw +90 deg turns the fingers (+x) to +y.
  q.head<3>() << 10.0, -5.0, 3.0;
  q[model.DofIndex("root_rz")] = 90 * kDeg;
  ForwardKinematics(model, q, &data);
  EXPECT_TRUE(Tip(data, Finger::kMiddle).isApprox(Eigen::Vector3d(10.0, 13.5, 3.0), 1e-12)) << Tip(data, Finger::kMiddle);
  EXPECT_TRUE(MarkerAt(model, data, "wrist_radial").isApprox(Eigen::Vector3d(10.0 - 2.8, -5.0, 3.3), 1e-12));
  // Pitch +90 deg points the fingers down (-z); roll +90 deg turns the back of the hand (+z) to -y.
  q.setZero();
  q[model.DofIndex("root_ry")] = 90 * kDeg;
  ForwardKinematics(model, q, &data);
  EXPECT_TRUE(Tip(data, Finger::kMiddle).isApprox(Eigen::Vector3d(0, 0, -18.5), 1e-12));
  q.setZero();
  q[model.DofIndex("root_rx")] = 90 * kDeg;
  ForwardKinematics(model, q, &data);
  EXPECT_TRUE(MarkerAt(model, data, "hand_back").isApprox(Eigen::Vector3d(4.0, -1.6, -0.8), 1e-12));
  // Intrinsic z-y'-x'': yaw 90 then pitch 90 still points the fingers straight down.
  q.setZero();
  q[model.DofIndex("root_rz")] = 90 * kDeg;
  q[model.DofIndex("root_ry")] = 90 * kDeg;
  ForwardKinematics(model, q, &data);
  EXPECT_TRUE(Tip(data, Finger::kMiddle).isApprox(Eigen::Vector3d(0, 0, -18.5), 1e-12));
  // (0, 2.8, 0.3): Ry(90) gives (0.3, 2.8, 0), then Rz(90) gives (-2.8, 0.3, 0).
  EXPECT_TRUE(MarkerAt(model, data, "wrist_radial").isApprox(Eigen::Vector3d(-2.8, 0.3, 0.0), 1e-12))
      << MarkerAt(model, data, "wrist_radial");
  // Positive MCP ry flexes towards the palm (-z): 5.12 + 3.15 + 2.00 below the MCP.
  q.setZero();
  q[model.DofIndex("middle_mcp_ry")] = 90 * kDeg;
  ForwardKinematics(model, q, &data);
  EXPECT_TRUE(Tip(data, Finger::kMiddle).isApprox(Eigen::Vector3d(8.23, 0, -10.27), 1e-12));
  // Positive MCP rz abducts towards the thumb (+y).
  q.setZero();
  q[model.DofIndex("middle_mcp_rz")] = 20 * kDeg;
  ForwardKinematics(model, q, &data);
  EXPECT_GT(Tip(data, Finger::kMiddle).y(), 3.0);
}

// Writes poses, runs tests/kinematics/fk_reference.py, and compares every site.
void CompareWithPython(const std::string& config, int num_poses, std::uint64_t seed) {
  const HandModel model = HandModel::FromToml(ConfigPath(config));
  ::handpose::testing::TempDir dir;
  Rng rng(seed);
  std::vector<Pose> poses;
  std::ostringstream text;
  text.precision(17);
  for (int i = 0; i < num_poses; ++i) {
    poses.push_back(model.RandomPose(&rng));
    poses.back().head<3>() *= 0.1;  // keep the root within +-50 cm for a well-conditioned comparison
    for (int d = 0; d < model.num_dofs(); ++d) text << (d ? " " : "") << poses.back()[d];
    text << "\n";
  }
  ::handpose::testing::WriteText(dir / "poses.txt", text.str());
  const auto result = ::handpose::testing::RunProcess(
      {::handpose::testing::DebianPython(), (SourceDir() / "tests" / "kinematics" / "fk_reference.py").string(),
       ConfigPath(config).string(), (dir / "poses.txt").string(), (dir / "out.txt").string()});
  ASSERT_EQ(result.exit_code, 0) << result.err;
  std::istringstream out(::handpose::testing::ReadText(dir / "out.txt"));
  HandModelData data(model);
  const int num_sites = kNumFingers + model.num_markers();
  for (int i = 0; i < num_poses; ++i) {
    ForwardKinematics(model, poses[i], &data);
    for (int s = 0; s < num_sites; ++s) {
      Eigen::Vector3d expected;
      out >> expected.x() >> expected.y() >> expected.z();
      ASSERT_TRUE(out) << "reference output too short";
      const Eigen::Vector3d got = s < kNumFingers ? Eigen::Vector3d(data.fingertip_world.row(s).transpose())
                                                  : Eigen::Vector3d(data.marker_world.row(s - kNumFingers).transpose());
      ASSERT_LT((got - expected).norm(), 1e-9)
          << config << " pose " << i << " site " << s << ": got " << got.transpose() << ", python "
          << expected.transpose();
    }
  }
}

TEST(ForwardKinematics, MatchesIndependentPythonReference48) {
  HANDPOSE_REQUIRE_PYTHON_MODULE("scipy");
  CompareWithPython("default-48dof.toml", 40, 11);
}

TEST(ForwardKinematics, MatchesIndependentPythonReference26) {
  HANDPOSE_REQUIRE_PYTHON_MODULE("scipy");
  CompareWithPython("hand-26dof.toml", 40, 12);
}

TEST(ForwardKinematics, JointRotationsStayOrthonormal) {
  for (const char* config : {"default-48dof.toml", "hand-26dof.toml"}) {
    const HandModel model = HandModel::FromToml(ConfigPath(config));
    HandModelData data(model);
    Rng rng(5);
    for (int trial = 0; trial < 50; ++trial) {
      ForwardKinematics(model, model.RandomPose(&rng), &data);
      for (const Eigen::Isometry3d& t : data.joint_world) {
        const Eigen::Matrix3d r = t.linear();
        ASSERT_TRUE((r.transpose() * r).isIdentity(1e-12));
        ASSERT_NEAR(r.determinant(), 1.0, 1e-12);
      }
    }
  }
}

// All site positions stacked: 5 fingertips, the markers, then `local` on `joint`.
Eigen::VectorXd StackedSites(const HandModelData& data, int joint, const Eigen::Vector3d& local) {
  const int num_markers = static_cast<int>(data.marker_world.rows());
  Eigen::VectorXd v(3 * (kNumFingers + num_markers + 1));
  for (int f = 0; f < kNumFingers; ++f) v.segment<3>(3 * f) = data.fingertip_world.row(f).transpose();
  for (int m = 0; m < num_markers; ++m) v.segment<3>(3 * (kNumFingers + m)) = data.marker_world.row(m).transpose();
  v.tail<3>() = data.joint_world[joint] * local;
  return v;
}

void CheckJacobians(const std::string& config, int trials) {
  const HandModel model = HandModel::FromToml(ConfigPath(config));
  HandModelData data(model);
  HandModelData probe(model);
  Rng rng(2024);
  Eigen::Matrix<double, 15, Eigen::Dynamic> tip_jacobian;
  Eigen::MatrixXd marker_jacobian;
  Eigen::Matrix3Xd point_jacobian(3, model.num_dofs());
  // A point rigidly attached to a finger segment, off every axis.
  const int joint = model.JointIndex("ring_pip");
  const Eigen::Vector3d local(1.3, -0.4, 0.7);
  const int rows_tip = 3 * kNumFingers;
  const int rows_marker = 3 * model.num_markers();
  const double h = 1e-6;
  for (int trial = 0; trial < trials; ++trial) {
    const Pose q = model.RandomPose(&rng);
    ForwardKinematics(model, q, &data);
    FingertipJacobian(model, data, &tip_jacobian);
    MarkerJacobian(model, data, &marker_jacobian);
    PointJacobian(model, data, joint, data.joint_world[joint] * local, point_jacobian);
    ASSERT_EQ(tip_jacobian.cols(), model.num_dofs());
    ASSERT_EQ(marker_jacobian.rows(), rows_marker);

    // Central differences, column by column.
    Eigen::MatrixXd numeric(rows_tip + rows_marker + 3, model.num_dofs());
    for (int d = 0; d < model.num_dofs(); ++d) {
      Pose x = q;
      x[d] = q[d] + h;
      ForwardKinematics(model, x, &probe);
      const Eigen::VectorXd up = StackedSites(probe, joint, local);
      x[d] = q[d] - h;
      ForwardKinematics(model, x, &probe);
      numeric.col(d) = (up - StackedSites(probe, joint, local)) / (2.0 * h);
    }
    const Eigen::MatrixXd tip_fd = numeric.topRows(rows_tip);
    const Eigen::MatrixXd marker_fd = numeric.middleRows(rows_tip, rows_marker);
    const Eigen::MatrixXd point_fd = numeric.bottomRows(3);
    // Relative to the largest entry (cm/rad, ~20 at most); cancellation error is ~1e-9.
    const double tip_scale = std::max(1.0, tip_fd.cwiseAbs().maxCoeff());
    ASSERT_LT((tip_jacobian - tip_fd).cwiseAbs().maxCoeff(), 1e-6 * tip_scale)
        << config << " trial " << trial << "\nanalytic\n" << tip_jacobian << "\nnumeric\n" << tip_fd;
    const double marker_scale = std::max(1.0, marker_fd.cwiseAbs().maxCoeff());
    ASSERT_LT((marker_jacobian - marker_fd).cwiseAbs().maxCoeff(), 1e-6 * marker_scale) << config << " trial " << trial;
    const double point_scale = std::max(1.0, point_fd.cwiseAbs().maxCoeff());
    ASSERT_LT((Eigen::MatrixXd(point_jacobian) - point_fd).cwiseAbs().maxCoeff(), 1e-6 * point_scale)
        << config << " trial " << trial;
  }
}

TEST(Jacobian, MatchesCentralDifferences48) { CheckJacobians("default-48dof.toml", 40); }
TEST(Jacobian, MatchesCentralDifferences26) { CheckJacobians("hand-26dof.toml", 40); }

TEST(Jacobian, FingertipsDependOnlyOnTheirChain) {
  const HandModel model = HandModel::FromToml(ConfigPath("default-48dof.toml"));
  HandModelData data(model);
  Rng rng(9);
  ForwardKinematics(model, model.RandomPose(&rng), &data);
  Eigen::Matrix<double, 15, Eigen::Dynamic> jacobian;
  FingertipJacobian(model, data, &jacobian);
  const int index_pip = model.DofIndex("index_pip_ry");
  EXPECT_TRUE(jacobian.middleRows<3>(0).col(index_pip).isZero(0.0));   // thumb row block
  EXPECT_FALSE(jacobian.middleRows<3>(3).col(index_pip).isZero(0.0));  // index row block
  // Root translation moves every fingertip one-to-one.
  for (int f = 0; f < kNumFingers; ++f) {
    EXPECT_TRUE((jacobian.block<3, 3>(3 * f, 0).isIdentity(1e-15)));
  }
}

TEST(ForwardKinematics, NoHeapAllocationPerCall) {
  const HandModel model = HandModel::FromToml(ConfigPath("default-48dof.toml"));
  HandModelData data(model);
  Rng rng(1);
  const Pose q = model.RandomPose(&rng);
  Eigen::Matrix<double, 15, Eigen::Dynamic> tip_jacobian(15, model.num_dofs());
  Eigen::MatrixXd marker_jacobian(3 * model.num_markers(), model.num_dofs());
  Eigen::Matrix3Xd point_jacobian(3, model.num_dofs());
  const long before = ::handpose::testing::AllocationCount();
  for (int i = 0; i < 10; ++i) {
    ForwardKinematics(model, q, &data);
    FingertipJacobian(model, data, &tip_jacobian);
    MarkerJacobian(model, data, &marker_jacobian);
    PointJacobian(model, data, 3, data.joint_world[3].translation(), point_jacobian);
  }
  EXPECT_EQ(::handpose::testing::AllocationCount() - before, 0);
  // The counter works: building a workspace allocates.
  const long before_build = ::handpose::testing::AllocationCount();
  { HandModelData other(model); }
  EXPECT_GT(::handpose::testing::AllocationCount() - before_build, 0);
}

TEST(FastSinCos, MatchesStandardLibrary) {
  Rng rng(77);
  double worst = 0.0;
  auto check = [&](double x) {
    double s, c;
    internal::FastSinCos(x, &s, &c);
    worst = std::max({worst, std::abs(s - std::sin(x)), std::abs(c - std::cos(x))});
  };
  for (int i = 0; i < 200000; ++i) check(rng.Uniform(-4.0, 4.0));
  for (int i = 0; i < 20000; ++i) check(rng.Uniform(-2e5, 2e5));  // includes the fallback range
  for (int k = -8; k <= 8; ++k) {
    for (double eps : {-1e-12, 0.0, 1e-12}) check(k * std::numbers::pi / 4 + eps);  // quadrant edges
  }
  EXPECT_LT(worst, 5e-16);
}

TEST(ForwardKinematics, BadInputThrowsInputError) {
  const HandModel model = HandModel::FromToml(ConfigPath("default-48dof.toml"));
  const HandModel small = HandModel::FromToml(ConfigPath("hand-26dof.toml"));
  HandModelData data(model);
  EXPECT_THROW(ForwardKinematics(model, Pose::Zero(47), &data), InputError);
  HandModelData wrong(small);
  EXPECT_THROW(ForwardKinematics(model, Pose::Zero(48), &wrong), InputError);
  Pose q = Pose::Zero(48);
  q[model.DofIndex("ring_dip_ry")] = std::nan("");
  try {
    ForwardKinematics(model, q, &data);
    ADD_FAILURE() << "no InputError for NaN";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("ring_dip_ry"), std::string::npos) << e.what();
  }
  Eigen::Matrix3Xd point_jacobian(3, 10);
  EXPECT_THROW(PointJacobian(model, data, 0, Eigen::Vector3d::Zero(), point_jacobian), InputError);
}

}  // namespace HANDPOSE_TEST_FILE_ID
}  // namespace
}  // namespace handpose::kinematics
