// The estimation simulator end to end on small sessions: every claim is checked on
// the written files (read back with the io readers) against the truth file, and the
// truth itself against an independent forward-kinematics pass in this test.
#include <algorithm>
#include <cmath>
#include <map>
#include <set>

#include <gtest/gtest.h>

#include "handpose/core/error.hpp"
#include "handpose/core/units.hpp"
#include "handpose/io/h5_file.hpp"
#include "handpose/mocap/mocap.hpp"
#include "handpose/touch/touch_log.hpp"
#include "handpose/touch/tuio.hpp"
#include "handpose/kinematics/forward_kinematics.hpp"
#include "handpose/synth/estimation.hpp"
#include "testing/testing.hpp"

namespace handpose::synth {
namespace {
namespace HANDPOSE_TEST_FILE_ID {

using kinematics::kNumFingers;
namespace fs = std::filesystem;

constexpr double kScale = 0.02;

struct Generated {
  testing::TempDir dir;
  EstimationResult result;
};

Generated* Generate(const EstimationOptions& options) {
  auto* g = new Generated;
  Provenance p;
  p.tool = "synth-test";
  p.seed = options.seed;
  g->result = SimulateEstimation(options, g->dir.path(), p);
  return g;
}

// (a) both sessions, both mocap formats, TUIO; (b) train only, twice the scale, CSV
// touch log, a given offset; (c) = (a)'s training session again (determinism).
class EstimationSim : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    EstimationOptions a;
    a.seed = 7;
    a.scale = kScale;
    a.mocap_format = MocapFormat::kBoth;
    a.threads = 2;
    a_ = Generate(a);
    EstimationOptions b = a;
    b.scale = 2 * kScale;
    b.sessions = {"train"};
    b.mocap_format = MocapFormat::kCsv;
    b.touch_format = TouchFormat::kCsv;
    b.offset_s = -3.25;
    b_ = Generate(b);
    EstimationOptions c = a;
    c.sessions = {"train"};
    c.mocap_format = MocapFormat::kC3d;
    c.threads = 1;
    c_ = Generate(c);
  }
  static void TearDownTestSuite() {
    delete a_;
    delete b_;
    delete c_;
  }
  static Generated* a_;
  static Generated* b_;
  static Generated* c_;

  static kinematics::HandModel Model() { return kinematics::HandModel::FromToml(DefaultHandModelPath()); }
  static io::H5Reader Truth(const Generated* g, const std::string& session) {
    return io::H5Reader(g->dir.path() / "truth" / (session + ".h5"), kTruthFormat, kTruthFormatVersion);
  }
};
Generated* EstimationSim::a_ = nullptr;
Generated* EstimationSim::b_ = nullptr;
Generated* EstimationSim::c_ = nullptr;

TEST_F(EstimationSim, ContactTipsOnThePlaneLiftedClearLimitsKept) {
  const kinematics::HandModel model = Model();
  kinematics::HandModelData data(model);
  for (const std::string session : {"train", "test"}) {
    const io::H5Reader truth = Truth(a_, session);
    for (const std::string group : {"mocap", "touch"}) {
      const Eigen::MatrixXd q = truth.ReadMatrixD(group + "/pose", model.num_dofs());
      const Eigen::MatrixXi state = truth.ReadMatrixI(group + "/finger_state", kNumFingers);
      ASSERT_EQ(q.rows(), state.rows());
      int contacts = 0, lifted = 0;
      double worst_contact = 0.0, lowest_lifted = 1e9;
      for (Eigen::Index i = 0; i < q.rows(); ++i) {
        const Eigen::VectorXd qi = q.row(i).transpose();
        ASSERT_TRUE(model.IsWithinLimits(qi, 1e-9)) << session << " " << group << " frame " << i;
        kinematics::ForwardKinematics(model, qi, &data);
        for (int f = 0; f < kNumFingers; ++f) {
          const double z = data.fingertip_world(f, 2);  // tablet frame, height = -z
          if (state(i, f) == 1) {
            ++contacts;
            worst_contact = std::max(worst_contact, std::abs(z));
          } else if (state(i, f) == 0) {
            ++lifted;
            lowest_lifted = std::min(lowest_lifted, -z);
          }
        }
        for (int j = 1; j < model.num_joints(); ++j)
          ASSERT_GT(-data.joint_world[static_cast<std::size_t>(j)].translation().z(), 0.45) << "joint " << j;
      }
      EXPECT_GT(contacts, 100) << session << " " << group;
      EXPECT_GT(lifted, 100) << session << " " << group;
      EXPECT_LT(worst_contact, 0.05) << session << " " << group << ": contact tip off the plane (cm)";
      EXPECT_GE(lowest_lifted, 1.0) << session << " " << group << ": lifted tip too low (cm)";
    }
  }
}

TEST_F(EstimationSim, TrainingProtocolCombinationsAndCounts) {
  const io::H5Reader truth = Truth(a_, "train");
  const std::vector<std::int32_t> masks = truth.ReadVector<std::int32_t>("episodes/mask");
  ASSERT_EQ(masks.size(), static_cast<std::size_t>(kTrainingTrials));
  std::map<int, int> trials;
  for (int m : masks) ++trials[m];
  ASSERT_EQ(trials.size(), 10u);
  int fives = 0, fours = 0, threes = 0, twos = 0;
  for (const auto& [m, count] : trials) {
    const int n = __builtin_popcount(static_cast<unsigned>(m));
    fives += n == 5;
    fours += n == 4;
    threes += n == 3;
    twos += n == 2;
    EXPECT_EQ(count, n == 5 ? 5 : 4) << "combination " << m;
  }
  EXPECT_EQ(fives, 1);
  EXPECT_EQ(fours, 2);
  EXPECT_EQ(threes, 3);
  EXPECT_EQ(twos, 4);
  // Every touch frame in contact shows one of the trial's fingers only.
  const std::vector<std::int32_t> frame_mask = truth.ReadVector<std::int32_t>("touch/contact_mask");
  const std::vector<std::int32_t> frame_episode = truth.ReadVector<std::int32_t>("touch/episode");
  for (std::size_t k = 0; k < frame_mask.size(); ++k) {
    if (frame_mask[k] == 0) continue;
    EXPECT_EQ(frame_mask[k] & ~masks[static_cast<std::size_t>(frame_episode[k])], 0) << "frame " << k;
  }
  const double target = kTrainingPostures * kScale;
  const auto protocol = truth.ReadAttrInt("counts", "protocol_frames");
  EXPECT_NEAR(static_cast<double>(protocol), target, 0.05 * target + 3);
}

TEST_F(EstimationSim, FrameCountsScale) {
  const double p1 = static_cast<double>(Truth(a_, "train").ReadAttrInt("counts", "protocol_frames"));
  const double p2 = static_cast<double>(Truth(b_, "train").ReadAttrInt("counts", "protocol_frames"));
  EXPECT_NEAR(p2 / p1, 2.0, 0.1);
  EXPECT_NEAR(p2, kTrainingPostures * 2 * kScale, 0.05 * kTrainingPostures * 2 * kScale + 3);
  // Test session: at least the thesis's kept frames, and more raw contact frames.
  const io::H5Reader test = Truth(a_, "test");
  const auto kept = test.ReadAttrInt("counts", "protocol_frames");
  const auto contact = test.ReadAttrInt("counts", "contact_frames");
  EXPECT_GE(static_cast<double>(kept), 0.95 * kTestKeptFrames * kScale);
  EXPECT_LT(static_cast<double>(kept), 2.0 * kTestKeptFrames * kScale + 120);
  EXPECT_GT(contact, kept);
}

// Markers in the files = FK of the true pose with the session's marker placement,
// mapped by the true tablet pose, plus noise; computed here independently.
void CheckMarkers(const io::MocapRecording& rec, const io::H5Reader& truth, const kinematics::HandModel& model) {
  const Eigen::MatrixXd q = truth.ReadMatrixD("mocap/pose", model.num_dofs());
  const Eigen::MatrixXd offset = truth.ReadMatrixD("model/marker_placement_offset_cm", 3);
  const Eigen::MatrixXd r = truth.ReadMatrixD("tablet/mocap_from_tablet_rotation", 3);
  const std::vector<double> t = truth.ReadVector<double>("tablet/mocap_from_tablet_translation_mm", 3);
  const double sd = truth.ReadScalar("mocap/marker_noise_sd_mm");
  ASSERT_EQ(rec.num_frames(), q.rows());
  ASSERT_EQ(rec.num_markers(), model.num_markers());
  EXPECT_DOUBLE_EQ(rec.rate_hz, 120.0);
  kinematics::HandModelData data(model);
  double worst = 0.0, sum2 = 0.0;
  long n = 0, gaps_tip = 0, gaps_palm = 0, tip_samples = 0, palm_samples = 0;
  for (int i = 0; i < rec.num_frames(); ++i) {
    kinematics::ForwardKinematics(model, q.row(i).transpose(), &data);
    for (int m = 0; m < rec.num_markers(); ++m) {
      const int mi = model.FindMarker(rec.marker_labels[static_cast<std::size_t>(m)]);
      ASSERT_GE(mi, 0) << rec.marker_labels[static_cast<std::size_t>(m)];
      const kinematics::Site& site = model.markers()[static_cast<std::size_t>(mi)];
      const Eigen::Vector3d local = site.offset_cm + offset.row(mi).transpose();
      const Eigen::Vector3d p_t = data.joint_world[static_cast<std::size_t>(site.joint)] * local;
      const Eigen::Vector3d p_m = r * (p_t * 10.0) + Eigen::Vector3d(t[0], t[1], t[2]);
      const bool tip = site.name.find("_tip") != std::string::npos;
      const bool palm = site.joint == 0;
      tip_samples += tip;
      palm_samples += palm;
      if (!rec.visible(i, m)) {
        gaps_tip += tip;
        gaps_palm += palm;
        continue;
      }
      const Eigen::Vector3d e = rec.positions_mm[static_cast<std::size_t>(i)].col(m) - p_m;
      worst = std::max(worst, e.cwiseAbs().maxCoeff());
      sum2 += e.squaredNorm();
      n += 3;
    }
  }
  EXPECT_LT(worst, 5.0 * sd + 0.05);
  EXPECT_NEAR(std::sqrt(sum2 / static_cast<double>(n)), sd, 0.1 * sd);
  // Fingertip markers near the surface drop out more often than the palm's.
  EXPECT_GT(static_cast<double>(gaps_tip) / static_cast<double>(tip_samples),
            2.0 * static_cast<double>(gaps_palm) / static_cast<double>(palm_samples));
  EXPECT_GT(gaps_tip, 0);
}

TEST_F(EstimationSim, MarkersInC3dAndCsvAgreeWithTheTruth) {
  const kinematics::HandModel model = Model();
  const io::H5Reader truth = Truth(a_, "train");
  const io::MocapRecording c3d = io::ReadMocap(a_->dir.path() / "train" / "mocap.c3d");
  const io::MocapRecording csv = io::ReadMocap(a_->dir.path() / "train" / "mocap.csv");
  CheckMarkers(c3d, truth, model);
  CheckMarkers(csv, truth, model);
  CheckMarkers(io::ReadMocap(a_->dir.path() / "test" / "mocap.c3d"), Truth(a_, "test"), model);
}

TEST_F(EstimationSim, ModelOutputsAreTheTruePoseInTheMocapFrame) {
  const kinematics::HandModel model = Model();
  const io::H5Reader truth = Truth(a_, "train");
  const Eigen::MatrixXd q = truth.ReadMatrixD("mocap/pose", model.num_dofs());
  const Eigen::Matrix3d r = truth.ReadMatrixD("tablet/mocap_from_tablet_rotation", 3);
  const std::vector<double> t = truth.ReadVector<double>("tablet/mocap_from_tablet_translation_mm", 3);
  const io::MocapRecording rec = io::ReadMocap(a_->dir.path() / "train" / "mocap.c3d");
  const io::MocapChannel* pos = rec.FindOutput("root_position");
  const io::MocapChannel* ang = rec.FindOutput("root_angles");
  const io::MocapChannel* pip = rec.FindOutput("index_pip_angles");
  ASSERT_NE(pos, nullptr);
  ASSERT_NE(ang, nullptr);
  ASSERT_NE(pip, nullptr);
  const int ry = model.DofIndex("index_pip_ry");
  for (int i = 0; i < rec.num_frames(); i += 7) {
    const Eigen::Vector3d p_t = q.row(i).head<3>().transpose();
    const Eigen::Vector3d p_m = r * (p_t * 10.0) + Eigen::Vector3d(t[0], t[1], t[2]);
    EXPECT_LT((pos->values.row(i).transpose() - p_m).cwiseAbs().maxCoeff(), 2.5) << "frame " << i;
    // Root orientation: compare rotation matrices, not Euler angles (no wrap issues).
    auto rot = [](double z, double y, double x) {
      return (Eigen::AngleAxisd(z, Eigen::Vector3d::UnitZ()) * Eigen::AngleAxisd(y, Eigen::Vector3d::UnitY()) *
              Eigen::AngleAxisd(x, Eigen::Vector3d::UnitX()))
          .toRotationMatrix();
    };
    const Eigen::Matrix3d want = r * rot(q(i, 3), q(i, 4), q(i, 5));
    const Eigen::Matrix3d got =
        rot(ang->values(i, 0) * kRadPerDeg, ang->values(i, 1) * kRadPerDeg, ang->values(i, 2) * kRadPerDeg);
    const double angle_deg = Eigen::AngleAxisd(want.transpose() * got).angle() * kDegPerRad;
    EXPECT_LT(angle_deg, 4.5) << "frame " << i;
    EXPECT_NEAR(pip->values(i, 1), q(i, ry) * kDegPerRad, 2.5) << "frame " << i;
  }
}

// Touch positions in the file = the true fingertips (FK here) in inches + ~1 mm noise.
void CheckTouch(const io::TouchLog& log, const io::H5Reader& truth, const kinematics::HandModel& model) {
  const Eigen::MatrixXd q = truth.ReadMatrixD("touch/pose", model.num_dofs());
  const std::vector<double> time_s = truth.ReadVector<double>("touch/time_s");
  const std::vector<std::int32_t> finger = truth.ReadVector<std::int32_t>("touch/contacts/finger");
  const std::vector<std::int32_t> mask = truth.ReadVector<std::int32_t>("touch/contact_mask");
  const double sd_in = truth.ReadScalar("touch/noise_sd_mm") / kMmPerInch;
  // Frame by frame: the log's contact set at each truth frame time.
  kinematics::HandModelData data(model);
  std::size_t e = 0;
  std::map<int, io::TouchContact> alive;
  double worst = 0.0;
  int checked = 0;
  for (std::size_t k = 0; k < time_s.size(); ++k) {
    while (e < log.events.size() && log.events[e].time_s <= time_s[k] + 1e-9) {
      const io::TouchEvent& ev = log.events[e++];
      if (ev.phase == io::TouchPhase::kEnd) {
        alive.erase(ev.contact_id);
      } else {
        alive[ev.contact_id] = {ev.contact_id, ev.x_in, ev.y_in};
      }
    }
    ASSERT_EQ(static_cast<int>(alive.size()), __builtin_popcount(static_cast<unsigned>(mask[k]))) << "frame " << k;
    kinematics::ForwardKinematics(model, q.row(static_cast<Eigen::Index>(k)).transpose(), &data);
    std::set<int> fingers;
    for (const auto& [id, c] : alive) {
      ASSERT_LT(static_cast<std::size_t>(id), finger.size());
      const int f = finger[static_cast<std::size_t>(id)];
      fingers.insert(f);
      const double dx = c.x_in - data.fingertip_world(f, 0) / kCmPerInch;
      const double dy = c.y_in - data.fingertip_world(f, 1) / kCmPerInch;
      worst = std::max({worst, std::abs(dx), std::abs(dy)});
      ++checked;
    }
    int want = 0;
    for (int f : fingers) want |= 1 << f;
    EXPECT_EQ(want, mask[k]) << "frame " << k;
  }
  EXPECT_GT(checked, 200);
  EXPECT_LT(worst, 5.0 * sd_in);
  EXPECT_GT(worst, 1.0 * sd_in);  // the noise is there
}

TEST_F(EstimationSim, TouchLogsAgreeWithTheTruth) {
  const kinematics::HandModel model = Model();
  io::TuioStats stats;
  const io::TouchLog tuio =
      io::ReadTuioLog(a_->dir.path() / "train" / "touch.osc", io::DeviceGeometry::IPad2(), {}, &stats);
  EXPECT_TRUE(stats.recorder_wrapped);
  EXPECT_EQ(tuio.repairs.Total(), 0) << tuio.repairs.Summary();
  const io::H5Reader truth = Truth(a_, "train");
  // The log's clock is the touch clock the truth lists, frame for frame.
  const std::vector<double> time_s = truth.ReadVector<double>("touch/time_s");
  ASSERT_EQ(tuio.frames.size(), time_s.size());
  for (std::size_t k = 0; k < time_s.size(); ++k) ASSERT_NEAR(tuio.frames[k].time_s, time_s[k], 1e-6);
  // Jittered ~60 Hz: intervals vary, none exactly 1/60.
  double min_dt = 1, max_dt = 0;
  for (std::size_t k = 1; k < time_s.size(); ++k) {
    min_dt = std::min(min_dt, time_s[k] - time_s[k - 1]);
    max_dt = std::max(max_dt, time_s[k] - time_s[k - 1]);
  }
  EXPECT_LT(min_dt, 1.0 / 60 - 0.0005);
  EXPECT_GT(max_dt, 1.0 / 60 + 0.0005);
  CheckTouch(tuio, truth, model);
  CheckTouch(io::ReadTuioLog(a_->dir.path() / "test" / "touch.osc", io::DeviceGeometry::IPad2()), Truth(a_, "test"),
             model);
  io::TouchCsvReadOptions csv_options;
  CheckTouch(io::ReadTouchCsv(b_->dir.path() / "train" / "touch.csv", io::DeviceGeometry::IPad2(), csv_options),
             Truth(b_, "train"), model);
}

// Contact onsets in both files: the touch log's begin events, mapped to the mocap
// clock by the truth's offset and drift, against the moment the fingertip (FK of the
// mocap file's model outputs, in the tablet frame) comes down to the surface.
std::vector<double> OnsetErrors(const io::MocapRecording& rec, const io::TouchLog& log, const io::H5Reader& truth,
                                const kinematics::HandModel& model, double offset_s, double drift_ppm) {
  const Eigen::Matrix3d r = truth.ReadMatrixD("tablet/mocap_from_tablet_rotation", 3);
  const std::vector<double> t = truth.ReadVector<double>("tablet/mocap_from_tablet_translation_mm", 3);
  const std::vector<std::int32_t> finger = truth.ReadVector<std::int32_t>("touch/contacts/finger");
  // Pose per mocap frame from the model outputs (mocap frame, degrees / mm).
  Eigen::MatrixXd tip_height(rec.num_frames(), kNumFingers);
  kinematics::HandModelData data(model);
  const io::MocapChannel* pos = rec.FindOutput("root_position");
  const io::MocapChannel* ang = rec.FindOutput("root_angles");
  for (int i = 0; i < rec.num_frames(); ++i) {
    Eigen::VectorXd q = Eigen::VectorXd::Zero(model.num_dofs());
    q.head<3>() = pos->values.row(i).transpose() / 10.0;
    q.segment<3>(3) = ang->values.row(i).transpose() * kRadPerDeg;
    for (const kinematics::Joint& j : model.joints()) {
      if (j.parent < 0 || j.num_dofs == 0) continue;
      const io::MocapChannel* ch = rec.FindOutput(j.name + "_angles");
      for (int d = 0; d < j.num_dofs; ++d) q[j.first_dof + d] = ch->values(i, d) * kRadPerDeg;
    }
    kinematics::ForwardKinematics(model, q, &data);
    for (int f = 0; f < kNumFingers; ++f) {
      const Eigen::Vector3d p_m = data.fingertip_world.row(f).transpose() * 10.0;
      tip_height(i, f) = -(r.transpose() * (p_m - Eigen::Vector3d(t[0], t[1], t[2]))).z();  // mm
    }
  }
  std::vector<double> errors;
  for (const io::TouchEvent& e : log.events) {
    if (e.phase != io::TouchPhase::kBegin) continue;
    const int f = finger[static_cast<std::size_t>(e.contact_id)];
    const double tm = offset_s + (1.0 + drift_ppm * 1e-6) * e.time_s;
    // The last frame before tm + 0.3 s where the tip is still above 3 mm, searching back.
    const int i_end = static_cast<int>(std::floor((tm + 0.3) * rec.rate_hz));
    const int i_begin = static_cast<int>(std::floor((tm - 0.6) * rec.rate_hz));
    if (i_begin < 0 || i_end >= rec.num_frames()) continue;
    int down = -1;
    for (int i = i_begin + 1; i <= i_end; ++i) {
      if (tip_height(i - 1, f) >= 3.0 && tip_height(i, f) < 3.0) down = i;
      if (down >= 0 && i / rec.rate_hz > tm + 0.05) break;
    }
    if (down >= 0) errors.push_back(down / rec.rate_hz - tm);
  }
  return errors;
}

double MedianAbs(std::vector<double> v) {
  for (double& x : v) x = std::abs(x);
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2), v.end());
  return v[v.size() / 2];
}

TEST_F(EstimationSim, TruthClockIsWhatTheFilesEncode) {
  const kinematics::HandModel model = Model();
  for (const Generated* g : {a_, b_}) {
    const io::H5Reader truth = Truth(g, "train");
    const double offset = truth.ReadScalar("clock/offset_s", "s");
    const double drift = truth.ReadScalar("clock/drift_ppm", "ppm");
    const bool csv = g == b_;
    const io::MocapRecording rec = io::ReadMocap(g->dir.path() / "train" / (csv ? "mocap.csv" : "mocap.c3d"));
    const io::TouchLog log = csv ? io::ReadTouchCsv(g->dir.path() / "train" / "touch.csv", io::DeviceGeometry::IPad2())
                                 : io::ReadTuioLog(g->dir.path() / "train" / "touch.osc", io::DeviceGeometry::IPad2());
    const std::vector<double> err = OnsetErrors(rec, log, truth, model, offset, drift);
    ASSERT_GT(err.size(), 100u);
    // The tip crosses 3 mm a little before the touch frame that first reports it
    // (descent speed, 60 Hz frames): within 50 ms; the same files read with a clock
    // 0.12 s off in either direction disagree by more.
    EXPECT_LT(MedianAbs(err), 0.05) << (csv ? "csv" : "c3d/tuio");
    EXPECT_GT(MedianAbs(OnsetErrors(rec, log, truth, model, offset + 0.12, drift)), 0.07);
    EXPECT_GT(MedianAbs(OnsetErrors(rec, log, truth, model, offset - 0.12, drift)), 0.07);
    EXPECT_GE(std::abs(drift), 10.0);
    EXPECT_LE(std::abs(drift), 80.0);
    // The truth's mocap times of the touch frames are the documented clock model.
    const std::vector<double> tt = truth.ReadVector<double>("touch/time_s");
    const std::vector<double> tm = truth.ReadVector<double>("touch/mocap_time_s");
    for (std::size_t k = 0; k < tt.size(); ++k) ASSERT_NEAR(tm[k], offset + (1 + drift * 1e-6) * tt[k], 1e-9);
  }
  EXPECT_DOUBLE_EQ(Truth(b_, "train").ReadScalar("clock/offset_s"), -3.25);
  EXPECT_EQ(b_->result.sessions.at(0).offset_s, -3.25);
}

TEST_F(EstimationSim, SameSeedSameData) {
  const io::MocapRecording x = io::ReadMocap(a_->dir.path() / "train" / "mocap.c3d");
  const io::MocapRecording y = io::ReadMocap(c_->dir.path() / "train" / "mocap.c3d");
  ASSERT_EQ(x.num_frames(), y.num_frames());
  for (int i = 0; i < x.num_frames(); ++i) {
    ASSERT_TRUE((x.visible.row(i) == y.visible.row(i)).all()) << "frame " << i;
    for (int m = 0; m < x.num_markers(); ++m) {
      if (!x.visible(i, m)) continue;
      ASSERT_EQ(x.positions_mm[static_cast<std::size_t>(i)].col(m), y.positions_mm[static_cast<std::size_t>(i)].col(m));
    }
  }
  ASSERT_EQ(x.model_outputs.size(), y.model_outputs.size());
  for (std::size_t c = 0; c < x.model_outputs.size(); ++c) EXPECT_EQ(x.model_outputs[c].values, y.model_outputs[c].values);
  EXPECT_EQ(testing::ReadText(a_->dir.path() / "train" / "touch.osc"), testing::ReadText(c_->dir.path() / "train" / "touch.osc"));
  // A different seed differs.
  EXPECT_NE(Truth(a_, "train").ReadScalar("clock/offset_s"), Truth(a_, "test").ReadScalar("clock/offset_s"));
}

TEST_F(EstimationSim, SessionDescriptorNamesTheFiles) {
  const std::string toml = testing::ReadText(a_->dir.path() / "train" / "session.toml");
  EXPECT_NE(toml.find("format = \"handpose.session-descriptor\""), std::string::npos);
  EXPECT_NE(toml.find("file = \"mocap.c3d\""), std::string::npos);
  EXPECT_NE(toml.find("file = \"touch.osc\""), std::string::npos);
  EXPECT_EQ(toml.find("truth"), std::string::npos);  // ground truth is never named
  const std::string csv = testing::ReadText(b_->dir.path() / "train" / "session.toml");
  EXPECT_NE(csv.find("file = \"mocap.csv\""), std::string::npos);
  EXPECT_NE(csv.find("file = \"touch.csv\"\nunits = \"in\""), std::string::npos);
  const io::H5Reader truth = Truth(a_, "train");
  EXPECT_EQ(truth.ReadProvenance().tool, "synth-test");
  EXPECT_EQ(truth.ReadProvenance().seed, 7u);
}

TEST(EstimationOptionsTest, BadOptionsAreUsageErrors) {
  testing::TempDir dir;
  EstimationOptions o;
  o.scale = 0.0;
  EXPECT_THROW(SimulateEstimation(o, dir.path(), {}), UsageError);
  o.scale = std::nan("");
  EXPECT_THROW(SimulateEstimation(o, dir.path(), {}), UsageError);
  o.scale = 0.02;
  o.sessions = {"tomorrow"};
  EXPECT_THROW(SimulateEstimation(o, dir.path(), {}), UsageError);
  EXPECT_THROW(ParseMocapFormat("trc"), UsageError);
  EXPECT_THROW(ParseTouchFormat("osc"), UsageError);
}

}  // namespace HANDPOSE_TEST_FILE_ID
}  // namespace
}  // namespace handpose::synth
