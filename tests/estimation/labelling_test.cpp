// Nearest neighbour (KD-tree vs brute force), generate-and-test labelling against an
// exhaustive search written here, recovery of true labels from permuted contacts, the
// nearest-neighbour baseline, and streaming label persistence.
#include <algorithm>
#include <numeric>

#include <gtest/gtest.h>

#include "handpose/core/error.hpp"
#include "handpose/core/rng.hpp"
#include "handpose/estimation/encoding_estimator.hpp"
#include "handpose/estimation/nearest_neighbour.hpp"
#include "handpose/estimation/nn_estimator.hpp"
#include "synthetic_session.hpp"
#include "testing/testing.hpp"

namespace handpose::estimation {
namespace {
namespace HANDPOSE_TEST_FILE_ID {

TEST(NearestNeighbour, KdTreeAgreesWithBruteForceOnRandomData) {
  for (int dim : {3, 10, 48}) {
    Rng rng(static_cast<std::uint64_t>(dim));
    Eigen::MatrixXd points(dim, 1500), queries(dim, 200);
    for (Eigen::Index i = 0; i < points.size(); ++i) points.data()[i] = rng.Normal();
    for (Eigen::Index i = 0; i < queries.size(); ++i) queries.data()[i] = rng.Normal(0, 1.2);
    const NearestNeighbourIndex index(points);
    const auto brute = index.NearestBruteForce(queries);
    for (Eigen::Index q = 0; q < queries.cols(); ++q) {
      // A plain loop, independent of both implementations.
      int best = -1;
      double best_d = 1e300;
      for (Eigen::Index p = 0; p < points.cols(); ++p) {
        const double d = (points.col(p) - queries.col(q)).squaredNorm();
        if (d < best_d) {
          best_d = d;
          best = static_cast<int>(p);
        }
      }
      const Neighbour tree = index.Nearest(queries.col(q));
      EXPECT_EQ(tree.index, best) << "dim " << dim << " query " << q;
      EXPECT_EQ(brute[static_cast<std::size_t>(q)].index, best) << "dim " << dim << " query " << q;
      EXPECT_NEAR(tree.distance_sq, best_d, 1e-12 * best_d);  // squared, as nanoflann's L2
      EXPECT_NEAR(brute[static_cast<std::size_t>(q)].distance_sq, best_d, 1e-12 * best_d);
      // A bound below the true distance finds nothing; one above finds the same point.
      EXPECT_EQ(index.Nearest(queries.col(q), 0.999 * best_d).index, -1);
      EXPECT_EQ(index.Nearest(queries.col(q), 1.001 * best_d).index, best);
    }
  }
  EXPECT_THROW(NearestNeighbourIndex(Eigen::MatrixXd(3, 0)), InputError);
}

TEST(NearestNeighbour, SurvivesMoves) {
  Eigen::MatrixXd points(2, 3);
  points << 0, 1, 5, 0, 1, 5;
  NearestNeighbourIndex a(points);
  NearestNeighbourIndex b(std::move(a));
  EXPECT_EQ(b.Nearest(Eigen::Vector2d(4, 4)).index, 2);
}

class Labelling : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    model_ = new kinematics::HandModel(test::LoadHand(testing::SourceDir()));
    test::SyntheticOptions o;
    o.trials = 10;
    o.frames_per_trial = 30;
    train_ = new TrainingSet(test::MakeSyntheticSession(*model_, o));
  }
  static void TearDownTestSuite() {
    delete train_;
    delete model_;
  }
  static EncodingEstimator MakeQuadratic(NnMethod method, bool self_database) {
    Eigen::MatrixXd inputs, targets;
    BuildEncoderProblem(*train_, -1.0, &inputs, &targets);
    PolynomialEncoder encoder = PolynomialEncoder::Fit(inputs, targets, train_->layout.wraps, {});
    // self_database: the database holds the encoder's own outputs for the true labels, so
    // the true assignment of a training frame scores exactly 0.
    Eigen::MatrixXd db = self_database ? encoder.EvaluateBatch(inputs) : targets;
    PoseSpaceOptions space;
    space.method = method;
    return EncodingEstimator(encoder, train_->layout, PoseDatabase(train_->layout, db, space));
  }
  static kinematics::HandModel* model_;
  static TrainingSet* train_;
};
kinematics::HandModel* Labelling::model_ = nullptr;
TrainingSet* Labelling::train_ = nullptr;

TEST_F(Labelling, AgreesWithIndependentExhaustiveSearch) {
  EncodingEstimator est = MakeQuadratic(NnMethod::kKdTree, false);
  EncodingEstimator brute = MakeQuadratic(NnMethod::kBruteForce, false);
  const PoseDatabase& db = est.database();
  Rng rng(5);
  Eigen::VectorXd pose(est.num_dofs()), pose_brute(est.num_dofs());
  for (int trial = 0; trial < 10; ++trial) {
    const int frame = trial * 30 + 7;
    LabelledTouch touch = train_->touches[frame];
    // Perturb so the frame is not in the training set.
    for (int f = 0; f < kFingers; ++f) touch.position_in.row(f) += Eigen::RowVector2d(rng.Normal(0, 0.15), rng.Normal(0, 0.15));
    const auto contacts = ContactsOf(touch, train_->contact_ids[frame]);
    const LabelResult got = est.EstimateUnlabelled(contacts, pose);
    const LabelResult got_brute = brute.EstimateUnlabelled(contacts, pose_brute);
    // Independent search: std::next_permutation over finger orders, u built by hand,
    // distance to every database pose by a plain loop.
    std::array<int, 5> order = {0, 1, 2, 3, 4};
    double best = 1e300;
    std::vector<int> best_fingers;
    const int k = static_cast<int>(contacts.size());
    double leftmost_x = 1e9, leftmost_y = 0;
    for (const auto& c : contacts)
      if (c.x_in < leftmost_x) {
        leftmost_x = c.x_in;
        leftmost_y = c.y_in;
      }
    do {
      std::vector<int> fingers(order.begin(), order.begin() + k);
      Eigen::VectorXd u(15);
      u.head(10).setConstant(-1.0);
      u.tail(5).setZero();
      for (int c = 0; c < k; ++c) {
        u[2 * fingers[c]] = contacts[c].x_in - leftmost_x;
        u[2 * fingers[c] + 1] = contacts[c].y_in - leftmost_y;
        u[10 + fingers[c]] = 1.0;
      }
      Eigen::VectorXd q(est.num_dofs()), point(est.num_dofs());
      est.encoder().Evaluate(u, q);
      db.Map(q, point);
      for (int i = 0; i < db.size(); ++i) {
        const double d = (db.index().points().col(i) - point).squaredNorm();
        if (d < best - 1e-15) {
          best = d;
          best_fingers = fingers;
        }
      }
    } while (std::next_permutation(order.begin(), order.end()));
    for (int c = 0; c < k; ++c) {
      EXPECT_EQ(got.assignment[c], best_fingers[c]) << "frame " << frame << " contact " << c;
      EXPECT_EQ(got_brute.assignment[c], best_fingers[c]) << "frame " << frame << " contact " << c;
    }
    EXPECT_NEAR(got.score, best, 1e-12 + 1e-9 * best);
    EXPECT_NEAR(got_brute.score, best, 1e-12 + 1e-9 * best);
    EXPECT_LT((pose - pose_brute).norm(), 1e-12);
    EXPECT_EQ(got.candidates, static_cast<int>(AllAssignments(k).size()));
  }
}

TEST_F(Labelling, PermutedTrainingContactsGetTheirTrueLabels) {
  EncodingEstimator quadratic = MakeQuadratic(NnMethod::kKdTree, true);
  NearestNeighbourEstimator nn(*train_);
  Rng rng(8);
  Eigen::VectorXd pose(quadratic.num_dofs());
  for (int frame = 0; frame < train_->size(); frame += 13) {
    const LabelledTouch& truth = train_->touches[frame];
    auto contacts = ContactsOf(truth, train_->contact_ids[frame]);
    std::vector<int> fingers;
    for (int f = 0; f < kFingers; ++f)
      if (truth.down(f)) fingers.push_back(f);
    std::vector<int> perm(contacts.size());
    std::iota(perm.begin(), perm.end(), 0);
    std::shuffle(perm.begin(), perm.end(), rng.engine());
    std::vector<Contact> shuffled;
    for (int p : perm) shuffled.push_back(contacts[p]);
    for (Estimator* est : {static_cast<Estimator*>(&quadratic), static_cast<Estimator*>(&nn)}) {
      const LabelResult r = est->EstimateUnlabelled(shuffled, pose);
      for (std::size_t c = 0; c < perm.size(); ++c)
        EXPECT_EQ(r.assignment[c], fingers[perm[c]]) << est->name() << " frame " << frame;
      EXPECT_NEAR(r.score, 0.0, 1e-12) << est->name();
    }
    // The NN baseline returns the stored pose itself for an exact training input.
    nn.EstimateUnlabelled(shuffled, pose);
    EXPECT_LT((pose - train_->poses.row(frame).transpose()).cwiseAbs().maxCoeff(), 1e-9);
  }
}

TEST_F(Labelling, LabelledEstimateRestoresTheWristOffset) {
  EncodingEstimator quadratic = MakeQuadratic(NnMethod::kKdTree, false);
  // Shifting every contact by (dx, dy) inches shifts the wrist by the same amount in cm
  // and changes nothing else: the translation invariance of §4.2.2.
  const LabelledTouch base = train_->touches[40];
  LabelledTouch moved = base;
  moved.position_in.rowwise() += Eigen::RowVector2d(1.25, -0.5);
  Eigen::VectorXd a(quadratic.num_dofs()), b(quadratic.num_dofs());
  quadratic.EstimateLabelled(base, a);
  quadratic.EstimateLabelled(moved, b);
  const PoseLayout& l = train_->layout;
  EXPECT_NEAR(b[l.root_tx] - a[l.root_tx], 1.25 * 2.54, 1e-9);
  EXPECT_NEAR(b[l.root_ty] - a[l.root_ty], -0.5 * 2.54, 1e-9);
  b[l.root_tx] = a[l.root_tx];
  b[l.root_ty] = a[l.root_ty];
  EXPECT_LT((a - b).norm(), 1e-9);
}

// Counts relabels; its labelling puts contact c on finger c.
class CountingEstimator final : public Estimator {
 public:
  std::string name() const override { return "counting"; }
  int num_dofs() const override { return 1; }
  void EstimateLabelled(const LabelledTouch& touch, Eigen::Ref<Eigen::VectorXd> pose) override {
    pose[0] = touch.down_mask;
  }
  LabelResult EstimateUnlabelled(const std::vector<Contact>& contacts, Eigen::Ref<Eigen::VectorXd> pose) override {
    ++relabels;
    LabelResult r;
    r.assignment.fill(-1);
    for (std::size_t c = 0; c < contacts.size(); ++c) r.assignment[c] = static_cast<std::int8_t>(next_finger + c);
    EstimateLabelled(ApplyAssignment(contacts, r.assignment), pose);
    return r;
  }
  int relabels = 0;
  int next_finger = 0;
};

TEST(StreamingLabeller, RelabelsOnlyWhenAnUnseenIdAppears) {
  CountingEstimator est;
  StreamingLabeller streaming;
  Eigen::VectorXd pose(1);
  bool relabelled = false;
  std::vector<Contact> frame = {{1.0, 1.0, 7}, {2.0, 1.0, 8}};
  streaming.Update(est, frame, pose, &relabelled);
  EXPECT_TRUE(relabelled);
  est.next_finger = 2;  // a relabel now would give different fingers
  frame[0].x_in = 1.3;  // same ids, moved: labels kept
  LabelResult r = streaming.Update(est, frame, pose, &relabelled);
  EXPECT_FALSE(relabelled);
  EXPECT_EQ(r.assignment[0], 0);
  EXPECT_EQ(r.assignment[1], 1);
  // Order of contacts changes: labels follow the ids, not the positions in the list.
  std::swap(frame[0], frame[1]);
  r = streaming.Update(est, frame, pose, &relabelled);
  EXPECT_FALSE(relabelled);
  EXPECT_EQ(r.assignment[0], 1);
  EXPECT_EQ(r.assignment[1], 0);
  // Lifting one contact keeps the other's label.
  r = streaming.Update(est, {frame[1]}, pose, &relabelled);
  EXPECT_FALSE(relabelled);
  EXPECT_EQ(r.assignment[0], 0);
  EXPECT_EQ(est.relabels, 1);
  // An unseen id relabels every contact.
  frame.push_back({3.0, 2.0, 9});
  r = streaming.Update(est, frame, pose, &relabelled);
  EXPECT_TRUE(relabelled);
  EXPECT_EQ(est.relabels, 2);
  EXPECT_EQ(r.assignment[0], 2);
  // Unknown ids (-1) relabel every frame.
  std::vector<Contact> anonymous = {{1.0, 1.0, -1}};
  streaming.Update(est, anonymous, pose, &relabelled);
  streaming.Update(est, anonymous, pose, &relabelled);
  EXPECT_EQ(est.relabels, 4);
  EXPECT_THROW(streaming.Update(est, {}, pose), InputError);
}

}  // namespace HANDPOSE_TEST_FILE_ID
}  // namespace
}  // namespace handpose::estimation
