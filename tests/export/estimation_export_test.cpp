// The exported runtime model computes what lib/estimation computes: streaming poses, finger
// labels, relabel events and labelling distances on a held-out session; PCA reduction with
// every component changes nothing, fewer components cost measured labelling accuracy.
#include <gtest/gtest.h>

#include "handpose/core/error.hpp"
#include "handpose/export/estimation_export.hpp"
#include "handpose/runtime/streaming_estimator.hpp"
#include "trained_model.hpp"

namespace handpose::exporter {
namespace {
namespace HANDPOSE_TEST_FILE_ID {

runtime::EstimationModelData Export(const estimation::EstimationModel& m, const ReductionOptions& r = {}) {
  return ToRuntimeEstimation(m, io::DeviceGeometry::IPad2(), r, Provenance{});
}

void ExpectStreamingMatches(estimation::Encoding encoding) {
  const auto& t = test::GetTrained(encoding);
  const test::Reference ref = test::TrainingSideStreaming(t.model, t.test);
  auto model = std::make_shared<const runtime::EstimationModel>(Export(t.model));
  runtime::StreamingEstimator est(model);
  std::vector<double> pose(static_cast<std::size_t>(model->num_dofs()));
  int relabels = 0, frames = 0;
  double worst = 0;
  for (int i = 0; i < t.test.size(); ++i) {
    if (i == 0 || t.test.trial[i] != t.test.trial[i - 1]) est.Reset();
    const auto contacts = test::FrameContacts(t.test, i);
    std::vector<runtime::Contact> rc;
    for (const auto& c : contacts) rc.push_back({c.id, c.x_in, c.y_in});
    runtime::FrameInfo info;
    const runtime::Status s = est.Update(rc.data(), static_cast<int>(rc.size()), pose.data(), &info);
    ASSERT_EQ(static_cast<int>(s), ref.status[i]) << "frame " << i;
    if (s != runtime::Status::kOk) continue;
    ++frames;
    EXPECT_EQ(info.relabelled ? 1 : 0, ref.relabelled[i]) << "frame " << i;
    for (std::size_t c = 0; c < rc.size(); ++c) EXPECT_EQ(info.finger[c], ref.finger[i][c]) << "frame " << i;
    if (info.relabelled) {
      ++relabels;
      // The runtime maps every assignment with one folded matrix (scale, basis and the KD
      // frame's rotation times the coefficients): another association of the same sums,
      // which the cubic fit's large cancelling coefficients amplify to ~1e-11 relative.
      EXPECT_NEAR(info.label_distance_sq, ref.score[i], 1e-9 * (1 + ref.score[i])) << "frame " << i;
    }
    for (int d = 0; d < model->num_dofs(); ++d) worst = std::max(worst, std::abs(pose[d] - ref.pose(i, d)));
  }
  // Same features, same coefficient product: equal up to the last bits.
  EXPECT_LT(worst, 1e-9) << "max |runtime - lib/estimation| (cm / rad)";
  EXPECT_GE(relabels, t.test.trial.back() + 1);  // at least one per trial
  EXPECT_GT(frames, 250);
  std::cout << EncodingName(encoding) << ": " << frames << " frames, " << relabels << " relabels, max |diff| " << worst
            << "\n";
}

TEST(EstimationExport, RuntimeStreamingMatchesLibEstimationQuadratic) { ExpectStreamingMatches(estimation::Encoding::kQuadratic); }
TEST(EstimationExport, RuntimeStreamingMatchesLibEstimationLinear) { ExpectStreamingMatches(estimation::Encoding::kLinear); }
TEST(EstimationExport, RuntimeStreamingMatchesLibEstimationCubic) { ExpectStreamingMatches(estimation::Encoding::kCubic); }

TEST(EstimationExport, FileRoundTripKeepsEveryValue) {
  const auto& t = test::GetTrained();
  io::DeviceGeometry g = io::DeviceGeometry::IPad2();
  g.orientation = io::ScreenOrientation::kLandscapeLeft;
  const auto d = ToRuntimeEstimation(t.model, g, {}, Provenance{});
  const auto bytes = runtime::Serialize(d.ToFile());
  const auto back = runtime::EstimationModelData::FromFile(runtime::Parse(bytes.data(), bytes.size()));
  EXPECT_EQ(back.coefficients, t.model.encoder.coefficients());
  EXPECT_EQ(back.dof_names, t.model.layout.dof_names);
  EXPECT_EQ(back.lifted_value_in, t.model.lifted_value_in);
  EXPECT_EQ(back.database, d.database);
  EXPECT_EQ(back.device.orientation, runtime::Orientation::kLandscapeLeft);
  EXPECT_EQ(back.degree, 2);
  EXPECT_EQ(back.database.cols(), t.model.database.rows());
}

TEST(EstimationExport, PcaWithEveryComponentChangesNoLabel) {
  const auto& t = test::GetTrained();
  const auto full = Export(t.model);
  const auto all = Export(t.model, {t.model.layout.num_dofs(), 0.0});
  EXPECT_NEAR(all.explained_variance, 1.0, 1e-12);
  const LabellingComparison c = CompareLabelling(full, all, t.test);
  EXPECT_EQ(c.accuracy_full, c.accuracy_reduced);
  EXPECT_EQ(c.accuracy_full_every_frame, c.accuracy_reduced_every_frame);
  EXPECT_NEAR(c.joint_angle_deg_full, c.joint_angle_deg_reduced, 1e-9);
  // The full runtime's accuracy is lib/estimation's: count the reference's correct labels.
  const test::Reference ref = test::TrainingSideStreaming(t.model, t.test);
  int frames = 0, correct = 0;
  for (int i = 0; i < t.test.size(); ++i) {
    std::vector<int> fingers;
    const auto contacts = test::FrameContacts(t.test, i, &fingers);
    if (contacts.size() < 2) continue;
    ++frames;
    bool ok = true;
    for (std::size_t k = 0; k < fingers.size(); ++k) ok = ok && ref.finger[i][k] == fingers[k];
    correct += ok;
  }
  EXPECT_EQ(c.frames, frames);
  EXPECT_DOUBLE_EQ(c.accuracy_full, static_cast<double>(correct) / frames);
}

TEST(EstimationExport, PcaReductionCostIsMeasured) {
  const auto& t = test::GetTrained();
  const auto full = Export(t.model);
  std::cout << "components  variance  bytes     streaming acc  every-frame acc  joint err (deg)\n";
  double previous_variance = 0;
  for (int r : {4, 8, 12, 20}) {
    const auto red = Export(t.model, {r, 0.0});
    EXPECT_EQ(red.database.rows(), r);
    EXPECT_GT(red.explained_variance, previous_variance);
    previous_variance = red.explained_variance;
    const LabellingComparison c = CompareLabelling(full, red, t.test);
    std::printf("%10d  %8.5f  %8zu  %.4f / %.4f  %.4f / %.4f    %.3f / %.3f\n", r, red.explained_variance,
                runtime::Serialize(red.ToFile()).size(), c.accuracy_reduced, c.accuracy_full,
                c.accuracy_reduced_every_frame, c.accuracy_full_every_frame, c.joint_angle_deg_reduced,
                c.joint_angle_deg_full);
    EXPECT_GT(c.frames, 250);
  }
  const auto by_variance = Export(t.model, {0, 0.99});
  EXPECT_GE(by_variance.explained_variance, 0.99);
  const auto fewer = Export(t.model, {static_cast<int>(by_variance.database.rows()) - 1, 0.0});
  EXPECT_LT(fewer.explained_variance, 0.99);  // the fewest components that reach 99 %
  EXPECT_THROW(Export(t.model, {3, 0.9}), ConfigError);
}

}  // namespace HANDPOSE_TEST_FILE_ID
}  // namespace
}  // namespace handpose::exporter
