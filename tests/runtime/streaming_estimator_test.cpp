// Streaming estimation: generate and test equals a brute-force search (assignment and
// margin), labels persist until an unseen id appears (§4.2.2), device units convert as
// lib/io does, bad frames give codes and messages, instances sharing a model are
// independent across threads.
#include <random>
#include <thread>

#include <gtest/gtest.h>

#include "handpose/touch/touch_log.hpp"
#include "synthetic_model.hpp"

namespace handpose::runtime {
namespace {
namespace HANDPOSE_TEST_FILE_ID {

std::shared_ptr<const EstimationModel> Model(int db = 400, int degree = 2) {
  return std::make_shared<const EstimationModel>(test::MakeModel(7, db, degree));
}

std::vector<std::array<double, 2>> RandomContacts(std::mt19937_64& rng, int k) {
  const auto hands = test::MakeHands(rng, 1);
  std::normal_distribution<double> noise(0.0, 0.1);
  std::vector<int> fingers = {0, 1, 2, 3, 4};
  std::shuffle(fingers.begin(), fingers.end(), rng);
  std::vector<std::array<double, 2>> c;
  for (int i = 0; i < k; ++i)
    c.push_back({5.0 + hands[0].tip_in[fingers[i]][0] + noise(rng), 4.0 + hands[0].tip_in[fingers[i]][1] + noise(rng)});
  return c;
}

TEST(StreamingEstimator, GenerateAndTestEqualsBruteForce) {
  for (int degree : {1, 2, 3}) {
    auto model = Model(300, degree);
    std::mt19937_64 rng(11);
    for (int trial = 0; trial < 40; ++trial) {
      const int k = 1 + trial % 5;
      const auto pts = RandomContacts(rng, k);
      StreamingEstimator est(model);
      std::vector<Contact> contacts;
      for (int c = 0; c < k; ++c) contacts.push_back({-1, pts[c][0], pts[c][1]});
      std::vector<double> pose(static_cast<std::size_t>(model->num_dofs()));
      FrameInfo info;
      ASSERT_EQ(est.Update(contacts.data(), k, pose.data(), &info), Status::kOk) << est.last_error();
      const test::BruteLabel ref = test::BruteForceLabel(*model, pts);
      EXPECT_TRUE(info.relabelled);
      const int expected_candidates[] = {0, 5, 20, 60, 120, 120};
      EXPECT_EQ(info.candidates, expected_candidates[k]);
      for (int c = 0; c < k; ++c) EXPECT_EQ(info.finger[c], ref.finger[c]) << "degree " << degree << " trial " << trial;
      EXPECT_NEAR(info.label_distance_sq, ref.best, 1e-12 * (1 + ref.best));
      EXPECT_NEAR(info.confidence, 1.0 - ref.best / ref.second, 1e-9);
      // The pose is the labelled estimate for the chosen assignment.
      double pos[kFingers][2] = {};
      std::uint8_t mask = 0;
      for (int c = 0; c < k; ++c) {
        pos[ref.finger[c]][0] = pts[c][0];
        pos[ref.finger[c]][1] = pts[c][1];
        mask = static_cast<std::uint8_t>(mask | 1 << ref.finger[c]);
      }
      std::vector<double> labelled(pose.size());
      est.EstimateLabelled(pos, mask, labelled.data());
      for (std::size_t d = 0; d < pose.size(); ++d) EXPECT_EQ(pose[d], labelled[d]);
    }
  }
}

TEST(StreamingEstimator, LabelledEstimateMatchesHandComputedLinearModel) {
  // Linear encoding with one nonzero coefficient per DOF: q = c0 + c * u_i, checked by hand.
  EstimationModelData m = test::MakeModel(1, 20, 1);
  m.coefficients.setZero();
  m.coefficients(0, 0) = 1.0;    // root_tx = 1 + 2 * x2 (relative), + origin x * 2.54
  m.coefficients(0, 3) = 2.0;    // feature 3 = u[2] = x2
  m.coefficients(6, 12) = -0.5;  // j1 = -0.5 * u[11] = -0.5 * s2
  m.coefficients(3, 0) = 3.5;    // root_rz wraps: 3.5 - 2 pi
  auto model = std::make_shared<const EstimationModel>(m);
  StreamingEstimator est(model);
  double pos[kFingers][2] = {{2.0, 3.0}, {2.5, 1.0}, {0, 0}, {0, 0}, {0, 0}};
  std::vector<double> q(10);
  ASSERT_EQ(est.EstimateLabelled(pos, 0b00011, q.data()), Status::kOk);
  EXPECT_DOUBLE_EQ(q[0], 1.0 + 2.0 * 0.5 + 2.0 * 2.54);
  EXPECT_DOUBLE_EQ(q[1], 3.0 * 2.54);
  EXPECT_DOUBLE_EQ(q[6], -0.5);
  EXPECT_NEAR(q[3], 3.5 - 2 * 3.141592653589793, 1e-15);
  // Finger 1 alone: it is the origin, the thumb is lifted at -1.
  ASSERT_EQ(est.EstimateLabelled(pos, 0b00010, q.data()), Status::kOk);
  EXPECT_DOUBLE_EQ(q[0], 1.0 + 2.5 * 2.54);
}

TEST(StreamingEstimator, LabelsPersistUntilAnUnseenIdAppears) {
  auto model = Model();
  StreamingEstimator est(model);
  std::mt19937_64 rng(5);
  const auto pts = RandomContacts(rng, 4);
  std::vector<double> pose(10);
  FrameInfo info;
  Contact c[4] = {{10, pts[0][0], pts[0][1]}, {11, pts[1][0], pts[1][1]}, {12, pts[2][0], pts[2][1]},
                  {13, pts[3][0], pts[3][1]}};
  ASSERT_EQ(est.Update(c, 3, pose.data(), &info), Status::kOk);
  ASSERT_TRUE(info.relabelled);
  const auto first = info.finger;
  // Same ids, moved and reordered: no relabel, each id keeps its finger.
  Contact moved[3] = {c[2], c[0], c[1]};
  for (auto& m : moved) m.x += 0.3;
  ASSERT_EQ(est.Update(moved, 3, pose.data(), &info), Status::kOk);
  EXPECT_FALSE(info.relabelled);
  EXPECT_EQ(info.candidates, 0);
  EXPECT_EQ(info.frames_since_relabel, 1);
  EXPECT_EQ(info.finger[0], first[2]);
  EXPECT_EQ(info.finger[1], first[0]);
  EXPECT_EQ(info.finger[2], first[1]);
  // A finger lifts: still no relabel.
  ASSERT_EQ(est.Update(c, 2, pose.data(), &info), Status::kOk);
  EXPECT_FALSE(info.relabelled);
  // An unseen id: relabel.
  ASSERT_EQ(est.Update(c, 4, pose.data(), &info), Status::kOk);
  EXPECT_TRUE(info.relabelled);
  EXPECT_EQ(info.candidates, 120);
  // An empty frame leaves the pose untouched and the labels in place.
  std::vector<double> before = pose;
  EXPECT_EQ(est.Update(nullptr, 0, pose.data(), &info), Status::kNoContacts);
  EXPECT_EQ(pose, before);
  ASSERT_EQ(est.Update(c, 4, pose.data(), &info), Status::kOk);
  EXPECT_FALSE(info.relabelled);
  // Unknown ids relabel every frame; Reset forgets the labels.
  Contact anon[2] = {{-1, pts[0][0], pts[0][1]}, {-1, pts[1][0], pts[1][1]}};
  for (int i = 0; i < 2; ++i) {
    ASSERT_EQ(est.Update(anon, 2, pose.data(), &info), Status::kOk);
    EXPECT_TRUE(info.relabelled);
  }
  ASSERT_EQ(est.Update(c, 2, pose.data(), &info), Status::kOk);
  EXPECT_TRUE(info.relabelled);
  est.Reset();
  ASSERT_EQ(est.Update(c, 2, pose.data(), &info), Status::kOk);
  EXPECT_TRUE(info.relabelled);
}

TEST(StreamingEstimator, BadFramesGiveCodesAndMessages) {
  auto model = Model();
  StreamingEstimator est(model);
  std::vector<double> pose(10, 7.0);
  Contact c[6] = {{1, 1, 1}, {2, 2, 2}, {3, 3, 3}, {4, 4, 4}, {5, 5, 5}, {6, 6, 6}};
  EXPECT_EQ(est.Update(c, 6, pose.data()), Status::kInput);
  EXPECT_NE(std::string(est.last_error()).find("got 6"), std::string::npos) << est.last_error();
  c[1].y = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(est.Update(c, 2, pose.data()), Status::kInput);
  EXPECT_NE(std::string(est.last_error()).find("contact 1 (id 2)"), std::string::npos) << est.last_error();
  c[1].y = std::numeric_limits<double>::infinity();
  EXPECT_EQ(est.Update(c, 2, pose.data()), Status::kInput);
  c[1] = {1, 2, 2};
  EXPECT_EQ(est.Update(c, 2, pose.data()), Status::kInput);
  EXPECT_NE(std::string(est.last_error()).find("distinct ids"), std::string::npos) << est.last_error();
  EXPECT_EQ(est.Update(c, -1, pose.data()), Status::kInput);
  EXPECT_EQ(est.Update(nullptr, 2, pose.data()), Status::kInvalidArgument);
  EXPECT_EQ(est.Update(c, 1, nullptr), Status::kInvalidArgument);
  for (double v : pose) EXPECT_EQ(v, 7.0);  // nothing written on failure
}

TEST(StreamingEstimator, DeviceUnitsConvertAsLibIo) {
  for (auto o : {io::ScreenOrientation::kLandscape, io::ScreenOrientation::kPortrait,
                 io::ScreenOrientation::kLandscapeLeft, io::ScreenOrientation::kLandscapeRight,
                 io::ScreenOrientation::kUpsideDown}) {
    for (bool bottom : {false, true}) {
      io::DeviceGeometry g;
      if (o == io::ScreenOrientation::kPortrait) std::swap(g.width_in, g.height_in), std::swap(g.width_px, g.height_px);
      g.orientation = o;
      g.origin = bottom ? io::RawOrigin::kBottomLeft : io::RawOrigin::kTopLeft;
      Device d;
      d.width_in = g.width_in;
      d.height_in = g.height_in;
      d.width_px = g.width_px;
      d.height_px = g.height_px;
      d.orientation = static_cast<Orientation>(static_cast<int>(o));
      d.bottom_left_origin = bottom;
      for (double u : {0.0, 0.25, 0.9})
        for (double v : {0.1, 0.5, 1.0}) {
          double x, y;
          ASSERT_TRUE(d.ToInches(u, v, InputUnits::kNormalized, &x, &y));
          const io::PointIn p = io::NormalizedToInches(g, u, v);
          EXPECT_DOUBLE_EQ(x, p.x_in);
          EXPECT_DOUBLE_EQ(y, p.y_in);
          ASSERT_TRUE(d.ToInches(u * 700, v * 500, InputUnits::kPixels, &x, &y));
          const io::PointIn q = io::PixelsToInches(g, u * 700, v * 500);
          EXPECT_DOUBLE_EQ(x, q.x_in);
          EXPECT_DOUBLE_EQ(y, q.y_in);
        }
    }
  }
  // The estimator applies the conversion: pixel input gives the inch input's pose.
  auto model = Model();
  StreamingEstimator a(model), b(model);
  b.set_units(InputUnits::kPixels);
  const double ppi = 132.0;
  Contact in[2] = {{1, 3.0, 2.0}, {2, 4.0, 1.5}};
  Contact px[2] = {{1, 3.0 * ppi, 2.0 * ppi}, {2, 4.0 * ppi, 1.5 * ppi}};
  std::vector<double> pa(10), pb(10);
  ASSERT_EQ(a.Update(in, 2, pa.data()), Status::kOk);
  ASSERT_EQ(b.Update(px, 2, pb.data()), Status::kOk);
  for (int d = 0; d < 10; ++d) EXPECT_NEAR(pa[d], pb[d], 1e-9);
}

TEST(StreamingEstimator, InstancesSharingAModelAreIndependentAcrossThreads) {
  auto model = Model();
  std::mt19937_64 rng(9);
  std::vector<std::vector<Contact>> frames;
  for (int i = 0; i < 200; ++i) {
    const int k = 1 + i % 5;
    const auto pts = RandomContacts(rng, k);
    std::vector<Contact> f;
    for (int c = 0; c < k; ++c) f.push_back({(i / 10) * 10 + c, pts[c][0], pts[c][1]});
    frames.push_back(f);
  }
  auto run = [&](std::vector<double>* out) {
    StreamingEstimator est(model);
    std::vector<double> pose(10);
    for (const auto& f : frames) {
      est.Update(f.data(), static_cast<int>(f.size()), pose.data());
      out->insert(out->end(), pose.begin(), pose.end());
    }
  };
  std::vector<double> sequential;
  run(&sequential);
  std::vector<std::vector<double>> results(4);
  std::vector<std::thread> threads;
  for (auto& r : results) threads.emplace_back(run, &r);
  for (auto& t : threads) t.join();
  for (const auto& r : results) EXPECT_EQ(r, sequential);
}

}  // namespace HANDPOSE_TEST_FILE_ID
}  // namespace
}  // namespace handpose::runtime
