// A real Python client (tests/runtime/ctypes_client.py: ctypes + h5py only) loads
// libhandpose_runtime.so, streams a recorded session file and checks every frame against the
// training side's predictions (lib/estimation's StreamingLabeller), written here as HDF5.
#include <gtest/gtest.h>

#include "handpose/core/atomic_file.hpp"
#include "handpose/estimation/session_file.hpp"
#include "handpose/export/estimation_export.hpp"
#include "handpose/io/h5_file.hpp"
#include "trained_model.hpp"

namespace handpose::exporter {
namespace {
namespace HANDPOSE_TEST_FILE_ID {

TEST(PythonClient, CtypesStreamingMatchesTrainingSide) {
#ifdef HANDPOSE_SANITIZED_BUILD
  GTEST_SKIP() << "sanitizer build: the instrumented .so cannot be dlopen'ed by an uninstrumented python3";
#endif
  HANDPOSE_REQUIRE_PYTHON_MODULE("h5py");
  const auto& t = test::GetTrained();
  testing::TempDir dir;
  estimation::WriteSession(dir / "session.h5", t.test, Provenance{});
  const auto data = ToRuntimeEstimation(t.model, io::DeviceGeometry::IPad2(), {}, Provenance{});
  const auto bytes = runtime::Serialize(data.ToFile());
  WriteFileAtomic(dir / "model.hprt", std::string(bytes.begin(), bytes.end()));
  const test::Reference ref = test::TrainingSideStreaming(t.model, t.test);
  {
    io::H5Writer w(dir / "reference.h5", "handpose.test_reference", 1);
    w.WriteMatrix("pose", ref.pose, "see dof_units");
    Eigen::MatrixXi finger(t.test.size(), 5);
    for (int i = 0; i < t.test.size(); ++i)
      for (int c = 0; c < 5; ++c) finger(i, c) = ref.finger[i][c];
    w.WriteMatrix("finger", finger);
    w.WriteVector("relabelled", ref.relabelled);
    w.WriteVector("status", ref.status);
    w.Commit();
  }
  const auto r = testing::RunProcess({testing::DebianPython(), (testing::SourceDir() / "tests/runtime/ctypes_client.py").string(),
                                      HANDPOSE_RUNTIME_SO, (dir / "model.hprt").string(), (dir / "session.h5").string(),
                                      (dir / "reference.h5").string(), "1e-9"});
  EXPECT_EQ(r.exit_code, 0) << r.out << r.err;
  EXPECT_NE(r.out.find("frames 300 mismatches 0"), std::string::npos) << r.out << r.err;
  // The check can fail: a perturbed reference is caught.
  {
    io::H5Writer w(dir / "reference.h5", "handpose.test_reference", 1);
    Eigen::MatrixXd pose = ref.pose;
    pose(17, 5) += 1e-6;
    w.WriteMatrix("pose", pose, "see dof_units");
    Eigen::MatrixXi finger(t.test.size(), 5);
    for (int i = 0; i < t.test.size(); ++i)
      for (int c = 0; c < 5; ++c) finger(i, c) = ref.finger[i][c];
    w.WriteMatrix("finger", finger);
    w.WriteVector("relabelled", ref.relabelled);
    w.WriteVector("status", ref.status);
    w.Commit();
  }
  const auto bad = testing::RunProcess({testing::DebianPython(), (testing::SourceDir() / "tests/runtime/ctypes_client.py").string(),
                                        HANDPOSE_RUNTIME_SO, (dir / "model.hprt").string(), (dir / "session.h5").string(),
                                        (dir / "reference.h5").string(), "1e-9"});
  EXPECT_EQ(bad.exit_code, 1) << bad.out << bad.err;
  EXPECT_NE(bad.out.find("frame 17:"), std::string::npos) << bad.out;
}

}  // namespace HANDPOSE_TEST_FILE_ID
}  // namespace
}  // namespace handpose::exporter
