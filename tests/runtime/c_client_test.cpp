// Runs the C client (tests/runtime/c_client.c, built as C against libhandpose_runtime.so)
// on a recorded stream and compares every output line with the C++ runtime in-process.
#include <fstream>
#include <random>
#include <sstream>

#include <gtest/gtest.h>

#include "synthetic_model.hpp"
#include "testing/testing.hpp"

namespace handpose::runtime {
namespace {
namespace HANDPOSE_TEST_FILE_ID {

TEST(CClient, StreamsFramesLikeTheCxxRuntime) {
  testing::TempDir dir;
  const EstimationModelData data = test::MakeModel(21, 300);
  WriteRuntimeFile((dir / "m.hprt").string(), data.ToFile());
  std::mt19937_64 rng(2);
  std::uniform_real_distribution<double> pos(1.0, 6.0);
  std::ostringstream frames;
  std::vector<std::vector<Contact>> all;
  for (int i = 0; i < 120; ++i) {
    const int k = i % 17 == 0 ? 0 : (i % 23 == 0 ? 6 : 1 + (i / 5) % 5);
    std::vector<Contact> f;
    for (int c = 0; c < k; ++c) f.push_back({(i / 12) * 10 + c, pos(rng), pos(rng)});
    if (i == 50) f[0].x = std::numeric_limits<double>::quiet_NaN();
    frames << k;
    for (const auto& c : f) frames << ' ' << c.id << ' ' << (std::isnan(c.x) ? std::string("nan") : std::to_string(c.x)) << ' ' << c.y;
    frames << '\n';
    // The C client reads what was printed: keep the same (rounded) values.
    std::istringstream back(frames.str().substr(frames.str().rfind('\n', frames.str().size() - 2) + 1));
    int kk;
    back >> kk;
    for (auto& c : f) {
      std::string x;
      back >> c.id >> x >> c.y;
      c.x = std::strtod(x.c_str(), nullptr);
    }
    all.push_back(f);
  }
  testing::WriteText(dir / "frames.txt", frames.str());
  const auto r = testing::RunProcess({HANDPOSE_C_CLIENT, (dir / "m.hprt").string(), (dir / "frames.txt").string(),
                                      (dir / "out.txt").string()});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  std::ifstream out(dir / "out.txt");
  std::string line;
  std::getline(out, line);
  EXPECT_EQ(line.rfind("# dofs 10 root_tx root_ty", 0), 0u) << line;
  StreamingEstimator cxx(std::make_shared<const EstimationModel>(data));
  int ok_frames = 0, errors = 0;
  for (const auto& f : all) {
    ASSERT_TRUE(std::getline(out, line));
    std::istringstream in(line);
    int status, relabelled;
    double confidence;
    in >> status >> relabelled >> confidence;
    double pose[10];
    FrameInfo info;
    const Status s = cxx.Update(f.data(), static_cast<int>(f.size()), pose, &info);
    ASSERT_EQ(status, static_cast<int>(s)) << line;
    if (s != Status::kOk) {
      if (static_cast<int>(s) < 0) {
        ++errors;
        EXPECT_NE(line.find("# update:"), std::string::npos) << line;
      }
      continue;
    }
    ++ok_frames;
    EXPECT_EQ(relabelled, info.relabelled ? 1 : 0);
    EXPECT_DOUBLE_EQ(confidence, info.confidence);
    int finger;
    for (int c = 0; c < 5; ++c) {
      in >> finger;
      EXPECT_EQ(finger, info.finger[c]);
    }
    for (double p : pose) {
      double v;
      in >> v;
      EXPECT_EQ(v, p);  // %.17g round-trips doubles exactly
    }
  }
  EXPECT_GT(ok_frames, 90);
  EXPECT_GE(errors, 5);  // six-contact frames and the NaN frame
  // A damaged model: the client reports the status and message and exits 2.
  auto bytes = Serialize(data.ToFile());
  bytes[40] ^= 1;
  std::ofstream(dir / "bad.hprt", std::ios::binary).write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
  const auto bad = testing::RunProcess({HANDPOSE_C_CLIENT, (dir / "bad.hprt").string(), (dir / "frames.txt").string(),
                                        (dir / "out2.txt").string()});
  EXPECT_EQ(bad.exit_code, 2);
  EXPECT_NE(bad.err.find("checksum mismatch (-6)"), std::string::npos) << bad.err;
}

}  // namespace HANDPOSE_TEST_FILE_ID
}  // namespace
}  // namespace handpose::runtime
