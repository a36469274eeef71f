// HandModel loading, DOF layout, limits and config errors.
#include "handpose/kinematics/hand_model.hpp"

#include <cmath>
#include <numbers>
#include <string>

#include <gtest/gtest.h>

#include "handpose/core/error.hpp"
#include "handpose/core/rng.hpp"
#include "testing/testing.hpp"

namespace handpose::kinematics {
namespace {
namespace HANDPOSE_TEST_FILE_ID {

using ::handpose::testing::SourceDir;

std::filesystem::path ConfigPath(const std::string& name) { return SourceDir() / "configs" / "hand" / name; }

TEST(HandModel, Default48DofHasTheThesisLayout) {
  const HandModel model = HandModel::FromToml(ConfigPath("default-48dof.toml"));
  EXPECT_EQ(model.name(), "default-48dof");
  EXPECT_EQ(model.side(), "right");
  EXPECT_EQ(model.num_dofs(), 48);
  EXPECT_EQ(model.num_markers(), 23);
  int ball = 0, free = 0, other_dofs = 0;
  for (const Joint& j : model.joints()) {
    if (j.type == JointType::kBall) ++ball;
    else if (j.type == JointType::kFree) ++free;
    else other_dofs += j.num_dofs;
  }
  EXPECT_EQ(ball, 14);
  EXPECT_EQ(free, 1);
  EXPECT_EQ(other_dofs, 0);
  const std::vector<std::string> root = {"root_tx", "root_ty", "root_tz", "root_rz", "root_ry", "root_rx"};
  for (int i = 0; i < 6; ++i) EXPECT_EQ(model.dof_names()[i], root[i]);
  EXPECT_EQ(model.dof_names()[6], "thumb_cmc_rz");
  EXPECT_EQ(model.dof_names()[7], "thumb_cmc_ry");
  EXPECT_EQ(model.dof_names()[8], "thumb_cmc_rx");
  EXPECT_EQ(model.FindDof("little_dip_ry"), -1);  // fixed in this model
  EXPECT_GE(model.FindDof("little_pip_ry"), 0);
  for (int d = 0; d < 48; ++d) {
    EXPECT_EQ(model.angular_mask()[d], d >= 3) << model.dof_names()[d];
    const bool wraps = model.dof_names()[d] == "root_rz" || model.dof_names()[d] == "root_rx";
    EXPECT_EQ(model.wrap_mask()[d], wraps) << model.dof_names()[d];
  }
  // Limits come out of the TOML in radians: index PIP flexion [-5, 110] deg.
  const int pip = model.DofIndex("index_pip_ry");
  EXPECT_NEAR(model.lower_limits()[pip], -5.0 * std::numbers::pi / 180.0, 1e-15);
  EXPECT_NEAR(model.upper_limits()[pip], 110.0 * std::numbers::pi / 180.0, 1e-15);
  EXPECT_DOUBLE_EQ(model.upper_limits()[model.DofIndex("root_tx")], 500.0);  // cm, not converted
  for (int j = 0; j < model.num_joints(); ++j) EXPECT_LT(model.joints()[j].parent, j);
  EXPECT_EQ(model.fingertips()[static_cast<int>(Finger::kRing)].name, "ring");
  EXPECT_EQ(model.joints()[model.fingertips()[0].joint].name, "thumb_ip");
}

TEST(HandModel, Hand26DofLoadsWithHingesAndUniversals) {
  const HandModel model = HandModel::FromToml(ConfigPath("hand-26dof.toml"));
  EXPECT_EQ(model.num_dofs(), 26);
  EXPECT_EQ(model.num_markers(), 23);
  const Joint& mcp = model.joints()[model.JointIndex("index_mcp")];
  EXPECT_EQ(mcp.type, JointType::kUniversal);
  EXPECT_EQ(model.dof_names()[mcp.first_dof], "index_mcp_rz");
  EXPECT_EQ(model.dof_names()[mcp.first_dof + 1], "index_mcp_ry");
  EXPECT_GE(model.FindDof("index_pip_ry"), 0);
  // The thumb MCP hinge has an oblique axis: no coordinate name, normalised axis.
  const int thumb_mcp = model.DofIndex("thumb_mcp_angle");
  EXPECT_EQ(model.dofs()[thumb_mcp].axis_id, -1);
  EXPECT_NEAR(model.dofs()[thumb_mcp].axis_local.norm(), 1.0, 1e-15);
}

TEST(HandModel, ClampAndRandomPoseRespectLimits) {
  for (const char* file : {"default-48dof.toml", "hand-26dof.toml"}) {
    const HandModel model = HandModel::FromToml(ConfigPath(file));
    Rng rng(7);
    Eigen::VectorXd lo_seen = Eigen::VectorXd::Constant(model.num_dofs(), 1e9);
    Eigen::VectorXd hi_seen = Eigen::VectorXd::Constant(model.num_dofs(), -1e9);
    for (int trial = 0; trial < 2000; ++trial) {
      const Pose q = model.RandomPose(&rng);
      ASSERT_TRUE(model.IsWithinLimits(q, 0.0)) << file;
      lo_seen = lo_seen.cwiseMin(q);
      hi_seen = hi_seen.cwiseMax(q);
    }
    // Sampling spans each range (2000 uniform draws reach within 1% of both ends).
    const Eigen::VectorXd span = model.upper_limits() - model.lower_limits();
    for (int d = 0; d < model.num_dofs(); ++d) {
      EXPECT_LT(lo_seen[d] - model.lower_limits()[d], 0.01 * span[d]) << model.dof_names()[d];
      EXPECT_LT(model.upper_limits()[d] - hi_seen[d], 0.01 * span[d]) << model.dof_names()[d];
    }

    for (int trial = 0; trial < 200; ++trial) {
      Pose q(model.num_dofs());
      for (int d = 0; d < q.size(); ++d) q[d] = rng.Uniform(-20.0, 20.0) * (model.angular_mask()[d] ? 1.0 : 100.0);
      const Pose raw = q;
      EXPECT_FALSE(trial == 0 && model.IsWithinLimits(raw));  // 20 rad is outside every finger limit
      model.ClampToLimits(q);
      ASSERT_TRUE(model.IsWithinLimits(q, 0.0));
      for (int d = 0; d < q.size(); ++d) {
        if (model.wrap_mask()[d]) {
          // Same angle, wrapped to (-pi, pi].
          EXPECT_NEAR(std::remainder(q[d] - raw[d], 2.0 * std::numbers::pi), 0.0, 1e-9);
          EXPECT_LE(std::abs(q[d]), std::numbers::pi + 1e-15);
        } else if (raw[d] < model.lower_limits()[d]) {
          EXPECT_EQ(q[d], model.lower_limits()[d]);
        } else if (raw[d] > model.upper_limits()[d]) {
          EXPECT_EQ(q[d], model.upper_limits()[d]);
        } else {
          EXPECT_EQ(q[d], raw[d]);
        }
      }
      Pose again = q;
      model.ClampToLimits(again);
      EXPECT_EQ(again, q);  // idempotent
    }
    const Pose neutral = model.NeutralPose();
    EXPECT_TRUE(model.IsWithinLimits(neutral));
    EXPECT_TRUE(neutral.isZero(0.0));  // every range in the shipped configs contains 0
  }
}

TEST(HandModel, LimitChecksRejectBadVectors) {
  const HandModel model = HandModel::FromToml(ConfigPath("default-48dof.toml"));
  Pose q = model.NeutralPose();
  EXPECT_TRUE(model.IsWithinLimits(q));
  q[model.DofIndex("index_pip_ry")] = 2.0;  // 114.6 deg > 110
  EXPECT_FALSE(model.IsWithinLimits(q));
  EXPECT_TRUE(model.IsWithinLimits(q, 0.1));
  q = model.NeutralPose();
  q[model.DofIndex("root_rz")] = 10.0;  // wraps: any finite yaw is valid
  EXPECT_TRUE(model.IsWithinLimits(q));
  q[0] = std::nan("");
  EXPECT_FALSE(model.IsWithinLimits(q));
  EXPECT_FALSE(model.IsWithinLimits(Eigen::VectorXd::Zero(47)));
  Eigen::VectorXd short_q = Eigen::VectorXd::Zero(47);
  EXPECT_THROW(model.ClampToLimits(short_q), InputError);
}

TEST(HandModel, DegreeConversionTouchesOnlyAngles) {
  const HandModel model = HandModel::FromToml(ConfigPath("default-48dof.toml"));
  Rng rng(3);
  const Pose q = model.RandomPose(&rng);
  const Eigen::VectorXd deg = model.ToDegrees(q);
  for (int d = 0; d < 3; ++d) EXPECT_EQ(deg[d], q[d]);
  EXPECT_NEAR(deg[5], q[5] * 180.0 / std::numbers::pi, 1e-12);
  EXPECT_TRUE(model.FromDegrees(deg).isApprox(q, 1e-14));
  EXPECT_THROW(model.ToDegrees(Eigen::VectorXd::Zero(3)), InputError);
}

// ---- Config errors ----------------------------------------------------------

// A small valid model; tests break one thing at a time.
std::string MiniToml(const std::string& extra_joint = "", const std::string& index_pip_override = "") {
  std::string index_pip = index_pip_override.empty() ? R"(
[[joint]]
name = "index_pip"
parent = "index_mcp"
type = "hinge"
axis = [0.0, 1.0, 0.0]
offset_cm = [4.9, 0.0, 0.0]
limits_deg = [[-5.0, 110.0]]
)"
                                                     : index_pip_override;
  std::string text = R"([model]
name = "mini"
side = "right"

[[joint]]
name = "root"
parent = "world"
type = "free"
offset_cm = [0.0, 0.0, 0.0]
limits_cm = [[-50.0, 50.0], [-50.0, 50.0], [-50.0, 50.0]]
limits_deg = [[-180.0, 180.0], [-90.0, 90.0], [-180.0, 180.0]]

[[joint]]
name = "index_mcp"
parent = "root"
type = "ball"
offset_cm = [8.0, 2.4, 0.0]
limits_deg = [[-30.0, 30.0], [-30.0, 90.0], [-20.0, 20.0]]
)" + index_pip + extra_joint;
  for (const char* finger : {"thumb", "index", "middle", "ring", "little"}) {
    text += std::string("\n[[fingertip]]\nfinger = \"") + finger +
            "\"\njoint = \"index_pip\"\noffset_cm = [2.0, 0.0, 0.0]\n";
  }
  text += "\n[[marker]]\nname = \"m1\"\njoint = \"root\"\noffset_cm = [0.0, 0.0, 1.0]\n";
  return text;
}

// Expects ConfigError whose message names the source and contains every fragment.
void ExpectConfigError(const std::string& text, const std::vector<std::string>& fragments) {
  try {
    HandModel::FromTomlString(text, "bad.toml");
    ADD_FAILURE() << "no ConfigError for:\n" << text;
  } catch (const ConfigError& e) {
    const std::string message = e.what();
    EXPECT_NE(message.find("bad.toml"), std::string::npos) << message;
    for (const std::string& f : fragments) EXPECT_NE(message.find(f), std::string::npos) << "'" << f << "' not in: " << message;
  }
}

TEST(HandModelConfig, MiniModelIsValid) {
  const HandModel model = HandModel::FromTomlString(MiniToml(), "mini.toml");
  EXPECT_EQ(model.num_dofs(), 10);
  EXPECT_EQ(model.num_markers(), 1);
}

TEST(HandModelConfig, UnknownParent) {
  ExpectConfigError(MiniToml("\n[[joint]]\nname = \"x\"\nparent = \"nowhere\"\ntype = \"fixed\"\noffset_cm = [0, 0, 0]\n"),
                    {"joint 'x'", "unknown joint \"nowhere\"", ":"});
}

TEST(HandModelConfig, ParentCycle) {
  const std::string cycle =
      "\n[[joint]]\nname = \"a\"\nparent = \"b\"\ntype = \"fixed\"\noffset_cm = [0, 0, 0]\n"
      "\n[[joint]]\nname = \"b\"\nparent = \"a\"\ntype = \"fixed\"\noffset_cm = [0, 0, 0]\n";
  ExpectConfigError(MiniToml(cycle), {"parent cycle", "a -> b -> a"});
  ExpectConfigError(MiniToml("\n[[joint]]\nname = \"s\"\nparent = \"s\"\ntype = \"fixed\"\noffset_cm = [0, 0, 0]\n"),
                    {"joint 's'", "own parent"});
}

TEST(HandModelConfig, DuplicateNames) {
  ExpectConfigError(MiniToml("\n[[joint]]\nname = \"index_mcp\"\nparent = \"root\"\ntype = \"fixed\"\noffset_cm = [0, 0, 0]\n"),
                    {"joint 'index_mcp'", "duplicate joint name"});
  ExpectConfigError(MiniToml() + "\n[[marker]]\nname = \"m1\"\njoint = \"root\"\noffset_cm = [1, 0, 0]\n",
                    {"marker 'm1'", "duplicate marker name"});
  ExpectConfigError(MiniToml() + "\n[[fingertip]]\nfinger = \"ring\"\njoint = \"root\"\noffset_cm = [1, 0, 0]\n",
                    {"fingertip #6", "second fingertip", "ring"});
}

TEST(HandModelConfig, BadJointType) {
  ExpectConfigError(MiniToml("\n[[joint]]\nname = \"x\"\nparent = \"root\"\ntype = \"slider\"\noffset_cm = [0, 0, 0]\n"),
                    {"joint 'x'", "expected one of free, ball, hinge, universal, fixed", "\"slider\""});
}

TEST(HandModelConfig, LimitsLowerAboveUpper) {
  ExpectConfigError(MiniToml("", R"(
[[joint]]
name = "index_pip"
parent = "index_mcp"
type = "hinge"
axis = [0.0, 1.0, 0.0]
offset_cm = [4.9, 0.0, 0.0]
limits_deg = [[110.0, -5.0]]
)"),
                    {"joint 'index_pip'", "limits_deg'[0]", "lower <= upper", "[110, -5]"});
}

TEST(HandModelConfig, WrongLimitCount) {
  ExpectConfigError(MiniToml("\n[[joint]]\nname = \"x\"\nparent = \"root\"\ntype = \"ball\"\noffset_cm = [0, 0, 0]\n"
                             "limits_deg = [[-1, 1], [-1, 1]]\n"),
                    {"joint 'x'", "expected an array of 3 [lower, upper] pairs, got an array of 2"});
}

TEST(HandModelConfig, MissingFields) {
  ExpectConfigError(MiniToml("\n[[joint]]\nname = \"x\"\nparent = \"root\"\ntype = \"fixed\"\n"),
                    {"joint 'x'", "missing required key 'offset_cm'"});
  ExpectConfigError(MiniToml("\n[[joint]]\nname = \"x\"\ntype = \"fixed\"\noffset_cm = [0, 0, 0]\n"),
                    {"joint 'x'", "missing required key 'parent'"});
  ExpectConfigError(MiniToml("\n[[joint]]\nname = \"x\"\nparent = \"root\"\ntype = \"ball\"\noffset_cm = [0, 0, 0]\n"),
                    {"joint 'x'", "missing required key 'limits_deg'"});
  ExpectConfigError(MiniToml("\n[[joint]]\nname = \"x\"\nparent = \"root\"\ntype = \"hinge\"\noffset_cm = [0, 0, 0]\n"
                             "limits_deg = [[-1, 1]]\n"),
                    {"joint 'x'", "missing required key 'axis'"});
  std::string no_thumb = MiniToml();
  const std::string thumb_tip = "\n[[fingertip]]\nfinger = \"thumb\"\njoint = \"index_pip\"\noffset_cm = [2.0, 0.0, 0.0]\n";
  no_thumb.erase(no_thumb.find(thumb_tip), thumb_tip.size());
  ExpectConfigError(no_thumb, {"no [[fingertip]] for finger \"thumb\""});
  std::string no_model = MiniToml();
  no_model.erase(0, no_model.find("[[joint]]"));
  ExpectConfigError(no_model, {"missing table [model]"});
}

TEST(HandModelConfig, BadValues) {
  ExpectConfigError(MiniToml("\n[[joint]]\nname = \"x\"\nparent = \"root\"\ntype = \"fixed\"\noffset_cm = [0, \"a\", 0]\n"),
                    {"joint 'x'", "'offset_cm'[1]: expected a number, got a string"});
  ExpectConfigError(MiniToml("\n[[joint]]\nname = \"x\"\nparent = \"root\"\ntype = \"fixed\"\noffset_cm = [0, 0]\n"),
                    {"joint 'x'", "expected an array of 3 numbers, got an array of 2"});
  ExpectConfigError(MiniToml("\n[[joint]]\nname = \"x\"\nparent = \"root\"\ntype = \"fixed\"\noffset_cm = [0, nan, 0]\n"),
                    {"joint 'x'", "expected a finite number"});
  ExpectConfigError(MiniToml("\n[[joint]]\nname = \"x\"\nparent = \"root\"\ntype = \"hinge\"\naxis = [0, 0, 0]\n"
                             "offset_cm = [0, 0, 0]\nlimits_deg = [[-1, 1]]\n"),
                    {"joint 'x'", "non-zero vector"});
  ExpectConfigError(MiniToml("\n[[joint]]\nname = \"x\"\nparent = \"root\"\ntype = \"universal\"\naxes = [\"y\", \"y\"]\n"
                             "offset_cm = [0, 0, 0]\nlimits_deg = [[-1, 1], [-1, 1]]\n"),
                    {"joint 'x'", "two different axes"});
  ExpectConfigError(MiniToml("\n[[joint]]\nname = \"x\"\nparent = \"root\"\ntype = \"fixed\"\noffset_cm = [0, 0, 0]\n"
                             "limits_deg = [[-1, 1]]\n"),
                    {"joint 'x'", "unknown key 'limits_deg'"});
  ExpectConfigError(MiniToml() + "\n[[marker]]\nname = \"m2\"\njoint = \"elbow\"\noffset_cm = [1, 0, 0]\n",
                    {"marker #2", "unknown joint \"elbow\""});
  std::string bad_side = MiniToml();
  bad_side.replace(bad_side.find("\"right\""), 7, "\"middle\"");
  ExpectConfigError(bad_side, {"[model]", "expected \"right\" or \"left\""});
}

TEST(HandModelConfig, RootProblems) {
  ExpectConfigError(MiniToml("\n[[joint]]\nname = \"root2\"\nparent = \"world\"\ntype = \"fixed\"\noffset_cm = [0, 0, 0]\n"),
                    {"joint 'root2'", "exactly one root"});
  std::string no_root = MiniToml();
  no_root.replace(no_root.find("parent = \"world\""), 16, "parent = \"index_mcp\"");
  ExpectConfigError(no_root, {"no root joint"});
}

TEST(HandModelConfig, SyntaxErrorNamesLine) {
  ExpectConfigError("[model]\nname = \"x\nside = \"right\"\n", {"bad.toml:2:", "TOML syntax error"});
}

TEST(HandModelConfig, ErrorsFromFilesNameThePath) {
  ::handpose::testing::TempDir dir;
  const auto path = dir / "broken-hand.toml";
  ::handpose::testing::WriteText(path, MiniToml("\n[[joint]]\nname = \"x\"\nparent = \"nowhere\"\ntype = \"fixed\"\noffset_cm = [0, 0, 0]\n"));
  try {
    HandModel::FromToml(path);
    ADD_FAILURE() << "no ConfigError";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find(path.string()), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("joint 'x'"), std::string::npos) << e.what();
  }
  EXPECT_THROW(HandModel::FromToml(dir / "missing.toml"), IoError);
}

TEST(HandModelConfig, JointsMayBeListedChildFirst) {
  // index_pip before its parent: the model reorders parents-first.
  std::string text = MiniToml("", "\n");
  text += R"(
[[joint]]
name = "index_pip"
parent = "index_mcp"
type = "hinge"
axis = [0.0, 1.0, 0.0]
offset_cm = [4.9, 0.0, 0.0]
limits_deg = [[-5.0, 110.0]]
)";
  const std::string mcp_start = "\n[[joint]]\nname = \"index_mcp\"";
  const std::size_t at = text.find(mcp_start);
  std::string mcp_block = text.substr(at, text.find("\n[[", at + 1) - at);
  text.erase(at, mcp_block.size());
  text += mcp_block;
  const HandModel model = HandModel::FromTomlString(text, "reordered.toml");
  EXPECT_LT(model.JointIndex("index_mcp"), model.JointIndex("index_pip"));
  EXPECT_EQ(model.num_dofs(), 10);
  EXPECT_THROW(model.JointIndex("nope"), ConfigError);
}

}  // namespace HANDPOSE_TEST_FILE_ID
}  // namespace
}  // namespace handpose::kinematics
