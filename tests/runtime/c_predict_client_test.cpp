// The C prediction client (c_predict_client.c, linked against libhandpose_runtime.so) streams
// two trials with invalid gaze frames and a bad sample; its likelihoods equal the C++
// runtime's (printed with 9 digits: 1e-7) and the float64 reference's (1e-5).
#include <cmath>
#include <sstream>

#include <gtest/gtest.h>

#include "handpose/runtime/streaming_predictor.hpp"
#include "synthetic_grasp_model.hpp"
#include "testing/testing.hpp"

namespace handpose::runtime {
namespace {
namespace HANDPOSE_TEST_FILE_ID {

TEST(CPredictClient, StreamsSamplesLikeTheCxxRuntime) {
  const auto data = test::MakeGraspModel(21, 3, 8, 1, 5, true, false);
  testing::TempDir dir;
  WriteRuntimeFile((dir / "g.hprt").string(), data.ToFile());
  const auto samples = test::RandomSamples(data, 24, 8);
  std::ostringstream text;
  for (int i = 0; i < 24; ++i) {
    if (i == 12) text << "reset\n";
    if (i == 6) text << "1 2 0.5\n";  // validity flag 0.5: refused, state unchanged
    for (float v : samples[std::size_t(i)]) text << (std::isnan(v) ? std::string("nan") : std::to_string(v)) << " ";
    text << "\n";
  }
  testing::WriteText(dir / "samples.txt", text.str());
  // The C++ side reads the same rounded text values.
  std::istringstream reread(text.str());
  for (const char* mode : {"windowed", "streaming"}) {
    const auto r = testing::RunProcess({HANDPOSE_C_PREDICT_CLIENT, (dir / "g.hprt").string(), mode,
                                        (dir / "samples.txt").string(), (dir / "out.txt").string()});
    ASSERT_EQ(r.exit_code, 0) << r.err;
    std::istringstream out(testing::ReadText(dir / "out.txt"));
    std::string line;
    std::getline(out, line);
    EXPECT_EQ(line, "# classes 3 idle power precision");
    StreamingPredictor cxx(std::make_shared<const GraspModel>(data),
                           std::string(mode) == "windowed" ? PredictionMode::kWindowed : PredictionMode::kStreaming);
    std::istringstream in(text.str());
    std::vector<std::vector<float>> trial;
    int frames = 0;
    while (std::getline(in, line)) {
      if (line == "reset") {
        cxx.Reset();
        trial.clear();
        continue;
      }
      std::istringstream fields(line);
      std::vector<float> s;
      std::string w;
      while (fields >> w) s.push_back(std::strtof(w.c_str(), nullptr));
      float like[3];
      const Status expected = cxx.Update(s.data(), 3, like);
      std::string got;
      ASSERT_TRUE(std::getline(out, got)) << "missing output line " << frames;
      std::istringstream g(got);
      int status = 99;
      g >> status;
      EXPECT_EQ(status, static_cast<int>(expected)) << got;
      if (expected != Status::kOk) {
        EXPECT_NE(got.find("0 or 1"), std::string::npos) << got;
        continue;
      }
      trial.push_back(s);
      const int begin = std::string(mode) == "windowed" ? std::max(0, int(trial.size()) - data.sequence_length) : 0;
      const auto ref = test::ReferenceLikelihoods(data, {trial.begin() + begin, trial.end()});
      for (int c = 0; c < 3; ++c) {
        double v = 0;
        g >> v;
        EXPECT_NEAR(v, like[c], 1e-7) << mode << " frame " << frames;
        EXPECT_NEAR(v, ref[std::size_t(c)], 1e-5) << mode << " frame " << frames;
      }
      ++frames;
    }
    EXPECT_EQ(frames, 24);
  }
  // A file that is not a runtime file is refused, naming it.
  const auto bad = testing::RunProcess({HANDPOSE_C_PREDICT_CLIENT, (dir / "samples.txt").string(), "windowed",
                                        (dir / "samples.txt").string(), (dir / "out.txt").string()});
  EXPECT_EQ(bad.exit_code, 2);
  EXPECT_NE(bad.err.find("samples.txt"), std::string::npos) << bad.err;
}

}  // namespace HANDPOSE_TEST_FILE_ID
}  // namespace
}  // namespace handpose::runtime
