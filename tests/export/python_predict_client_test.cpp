// A real Python client (tests/runtime/ctypes_predict_client.py: ctypes + numpy only) loads
// libhandpose_runtime.so and a runtime file exported from a trained gaze network, streams the
// samples (invalid gaze frames as nan) and matches libtorch's Predict likelihoods within 1e-5.
#include <cmath>
#include <sstream>

#include <gtest/gtest.h>

#include "handpose/core/atomic_file.hpp"
#include "handpose/export/grasp_export.hpp"
#include "trained_grasp_model.hpp"

namespace handpose::exporter {
namespace {
namespace HANDPOSE_TEST_FILE_ID {

std::string Csv(const Eigen::MatrixXf& m, const std::vector<int>* first_column = nullptr) {
  std::ostringstream out;
  out.precision(9);
  for (Eigen::Index r = 0; r < m.rows(); ++r) {
    if (first_column) out << (*first_column)[static_cast<std::size_t>(r)] << ",";
    for (Eigen::Index c = 0; c < m.cols(); ++c) {
      if (std::isnan(m(r, c))) out << "nan";
      else out << m(r, c);
      out << (c + 1 < m.cols() ? "," : "\n");
    }
  }
  return out.str();
}

TEST(PythonPredictClient, CtypesMatchesLibtorch) {
#ifdef HANDPOSE_SANITIZED_BUILD
  GTEST_SKIP() << "sanitizer build: the instrumented .so cannot be dlopen'ed by an uninstrumented python3";
#endif
  HANDPOSE_REQUIRE_PYTHON_MODULE("numpy");
  const auto& t = test::GetTrainedGrasp(prediction::NetworkKind::kGaze);
  testing::TempDir dir;
  const auto bytes = runtime::Serialize(ToRuntimeGrasp(t.weights, Provenance{}).ToFile());
  WriteFileAtomic(dir / "gaze.hprt", std::string(bytes.begin(), bytes.end()));
  std::vector<int> trial(t.data.trial.begin(), t.data.trial.end());
  testing::WriteText(dir / "samples.csv", Csv(test::RawChannels(t, std::nanf("")), &trial));
  for (const auto& [mode, reference] : {std::pair<std::string, const Eigen::MatrixXf*>{"windowed", &t.windowed},
                                        {"streaming", &t.streaming}}) {
    testing::WriteText(dir / "reference.csv", Csv(*reference));
    const auto r = testing::RunProcess({testing::DebianPython(),
                                        (testing::SourceDir() / "tests/runtime/ctypes_predict_client.py").string(),
                                        HANDPOSE_RUNTIME_SO, (dir / "gaze.hprt").string(), (dir / "samples.csv").string(),
                                        (dir / "reference.csv").string(), mode, "1e-5"});
    EXPECT_EQ(r.exit_code, 0) << mode << ": " << r.out << r.err;
    EXPECT_NE(r.out.find("frames 64 classes 3"), std::string::npos) << r.out;
    std::cout << mode << ": " << r.out;
  }
  // A corrupted file is refused with the runtime's message.
  testing::WriteText(dir / "broken.hprt", std::string(bytes.begin(), bytes.begin() + 100));
  const auto bad = testing::RunProcess({testing::DebianPython(),
                                        (testing::SourceDir() / "tests/runtime/ctypes_predict_client.py").string(),
                                        HANDPOSE_RUNTIME_SO, (dir / "broken.hprt").string(), (dir / "samples.csv").string(),
                                        (dir / "reference.csv").string(), "windowed", "1e-5"});
  EXPECT_EQ(bad.exit_code, 2);
  EXPECT_NE(bad.err.find("broken.hprt"), std::string::npos) << bad.err;
}

}  // namespace HANDPOSE_TEST_FILE_ID
}  // namespace
}  // namespace handpose::exporter
