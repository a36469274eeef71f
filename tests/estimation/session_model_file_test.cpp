// Session and model files: round trips through HDF5, read back independently with h5py,
// and the error messages for missing, foreign, inconsistent and NaN-carrying files.
#include <sstream>

#include <fmt/format.h>
#include <gtest/gtest.h>

#include "handpose/core/error.hpp"
#include "handpose/estimation/model_file.hpp"
#include "handpose/estimation/session_file.hpp"
#include "handpose/io/h5_file.hpp"
#include "synthetic_session.hpp"
#include "testing/testing.hpp"

namespace handpose::estimation {
namespace {
namespace HANDPOSE_TEST_FILE_ID {

class Files : public ::testing::Test {
 protected:
  void SetUp() override {
    model_ = std::make_unique<kinematics::HandModel>(test::LoadHand(testing::SourceDir()));
    test::SyntheticOptions o;
    o.trials = 4;
    o.frames_per_trial = 20;
    set_ = test::MakeSyntheticSession(*model_, o);
    path_ = (tmp_ / "session.h5").string();
    WriteSession(path_, set_, Provenance{});
  }
  std::string Message(const std::function<void()>& f) {
    try {
      f();
    } catch (const Error& e) {
      return e.what();
    }
    return "no error";
  }
  testing::TempDir tmp_;
  std::unique_ptr<kinematics::HandModel> model_;
  TrainingSet set_;
  std::string path_;
};

TEST_F(Files, SessionRoundTrip) {
  const TrainingSet back = ReadSession(path_, model_.get());
  ASSERT_EQ(back.size(), set_.size());
  EXPECT_EQ(back.layout.dof_names, set_.layout.dof_names);
  EXPECT_EQ(back.layout.wraps, set_.layout.wraps);
  EXPECT_EQ((back.poses - set_.poses).cwiseAbs().maxCoeff(), 0.0);
  for (int i = 0; i < set_.size(); ++i) {
    EXPECT_EQ(back.touches[i].down_mask, set_.touches[i].down_mask);
    for (int f = 0; f < kFingers; ++f)
      if (set_.touches[i].down(f)) {
        EXPECT_EQ(back.touches[i].position_in.row(f), set_.touches[i].position_in.row(f));
      }
  }
  EXPECT_EQ(back.trial, set_.trial);
  // Without a model the wrapping DOFs come from the root convention; here they agree.
  EXPECT_EQ(ReadSession(path_).layout.wraps, set_.layout.wraps);
}

TEST_F(Files, SessionErrorsNameFileAndRecord) {
  EXPECT_THROW(ReadSession((tmp_ / "missing.h5").string()), IoError);
  {
    io::H5Writer w(tmp_ / "foreign.h5", "handpose.predictions", 1);
    w.Commit();
  }
  const std::string foreign = Message([&] { ReadSession((tmp_ / "foreign.h5").string()); });
  EXPECT_NE(foreign.find("handpose.session"), std::string::npos) << foreign;
  // A frame whose contact flag disagrees with its touch position.
  TrainingSet bad = set_;
  bad.touches[5].position_in(4, 0) = -1.0;
  bad.touches[5].position_in(4, 1) = -1.0;
  bad.touches[5].down_mask |= 0x10;
  WriteSession(tmp_ / "bad.h5", bad, Provenance{});
  const std::string msg = Message([&] { ReadSession((tmp_ / "bad.h5").string()); });
  EXPECT_NE(msg.find("bad.h5"), std::string::npos) << msg;
  EXPECT_NE(msg.find("frame 5"), std::string::npos) << msg;
  // Time going backwards.
  TrainingSet back = set_;
  back.time_s[7] = back.time_s[6] - 0.1;
  WriteSession(tmp_ / "back.h5", back, Provenance{});
  const std::string msg2 = Message([&] { ReadSession((tmp_ / "back.h5").string()); });
  EXPECT_NE(msg2.find("time_s[7]"), std::string::npos) << msg2;
  EXPECT_NE(msg2.find("strictly increasing"), std::string::npos) << msg2;
  // NaN in a pose.
  TrainingSet nan = set_;
  nan.poses(3, 10) = std::nan("");
  WriteSession(tmp_ / "nan.h5", nan, Provenance{});
  const std::string msg3 = Message([&] { ReadSession((tmp_ / "nan.h5").string()); });
  EXPECT_NE(msg3.find("frame 3"), std::string::npos) << msg3;
}

TEST_F(Files, ModelRoundTripAndH5pyView) {
  EncoderFitOptions options;
  EstimationModel m = TrainEncodingModel(set_, options);
  m.provenance.tool = "test";
  const auto model_path = tmp_ / "model.h5";
  WriteEstimationModel(model_path, m);
  const EstimationModel back = ReadEstimationModel(model_path);
  EXPECT_EQ(back.encoder.encoding(), Encoding::kQuadratic);
  EXPECT_EQ((back.encoder.coefficients() - m.encoder.coefficients()).cwiseAbs().maxCoeff(), 0.0);
  EXPECT_EQ(back.layout.dof_names, m.layout.dof_names);
  EXPECT_EQ(back.fit_summary.numerical_rank, m.fit_summary.numerical_rank);
  EXPECT_EQ(back.database.rows(), m.database.rows());
  EXPECT_EQ(back.provenance.tool, "test");
  // The estimators built from both give the same pose.
  EncodingEstimator a = m.MakeEstimator(), b = back.MakeEstimator();
  Eigen::VectorXd qa(a.num_dofs()), qb(b.num_dofs());
  a.EstimateLabelled(set_.touches[11], qa);
  b.EstimateLabelled(set_.touches[11], qb);
  EXPECT_EQ((qa - qb).cwiseAbs().maxCoeff(), 0.0);

  HANDPOSE_REQUIRE_PYTHON_MODULE("h5py");
  // An h5py user evaluates the quadratic from the documented feature order by hand.
  const std::string script =
      "import h5py, numpy as np, sys\n"
      "f = h5py.File(sys.argv[1], 'r')\n"
      "assert f.attrs['format'] == 'handpose.estimation_model'\n"
      "assert f.attrs['encoding'] == 'quadratic'\n"
      "c = f['coefficients'][()]\n"
      "u = np.array([float(v) for v in sys.argv[2].split(',')])\n"
      "phi = [1.0] + list(u) + [u[i] * u[j] for i in range(15) for j in range(i, 15)]\n"
      "print(c.shape[0], c.shape[1], ' '.join('%.17g' % v for v in c @ np.array(phi)))\n";
  testing::WriteText(tmp_ / "eval.py", script);
  Eigen::VectorXd u(15);
  BuildInput(set_.touches[11], -1.0, u);
  std::string u_text;
  for (int i = 0; i < 15; ++i) u_text += (i ? "," : "") + fmt::format("{:.17g}", u[i]);
  const auto run = testing::RunProcess({testing::DebianPython(), (tmp_ / "eval.py").string(), model_path.string(), u_text});
  ASSERT_EQ(run.exit_code, 0) << run.err;
  std::stringstream ss(run.out);
  int rows = 0, cols = 0;
  ss >> rows >> cols;
  EXPECT_EQ(rows, 48);
  EXPECT_EQ(cols, 136);
  Eigen::VectorXd mine(48);
  m.encoder.Evaluate(u, mine);
  for (int d = 0; d < 48; ++d) {
    double v = 0;
    ss >> v;
    if (m.layout.wraps[d]) v = WrapAngleRad(v);
    EXPECT_NEAR(v, mine[d], 1e-9) << m.layout.dof_names[d];
  }
}

}  // namespace HANDPOSE_TEST_FILE_ID
}  // namespace
}  // namespace handpose::estimation
