// handpose-train as a user runs it: a tiny sample file written here, --config with a shipped
// file, JSON summary and model folder, exit codes for bad input, SIGINT-style stop + --resume.
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "handpose/io/grasp_samples.hpp"
#include "handpose/prediction/train.hpp"
#include "testing/testing.hpp"
#include "toy_grasps.hpp"

namespace handpose {
namespace {
namespace HANDPOSE_TEST_FILE_ID {

struct Cli : ::testing::Test {
  testing::TempDir tmp;
  void SetUp() override { io::WriteGraspSamples(tmp / "samples.h5", testing::ToyGrasps({})); }
  std::vector<std::string> Base(const std::string& out) {
    return {"--data", (tmp / "samples.h5").string(), "--network", "gaze", "--config",
            (testing::SourceDir() / "configs/train/gaze.toml").string(), "--sequence-length", "6",
            "--epochs", "3", "--batch-size", "8", "--learning-rate", "0.05", "--out", (tmp / out).string(),
            "--quiet", "--json"};
  }
};

TEST_F(Cli, TrainsAndWritesAModelFolder) {
  auto args = Base("m");
  args.insert(args.end(), {"--val-subjects", "s2"});
  const auto r = testing::RunApp("handpose-train", args);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_TRUE(j["ok"].get<bool>());
  EXPECT_EQ(j["epochs"], 3);
  EXPECT_TRUE(j.contains("val_error"));
  for (const char* f : {"model.json", "config.toml", "best.pt", "last.pt", "log.csv", "class_names.txt"})
    EXPECT_TRUE(std::filesystem::exists(tmp / "m" / f)) << f;
  const auto model = prediction::LoadTrainedModel(tmp / "m");
  EXPECT_EQ(model.config().sequence_length, 6);       // command line beats the config file
  EXPECT_EQ(model.config().lstm_hidden, 64);          // from configs/train/gaze.toml
  EXPECT_EQ(model.class_names().size(), 3u);
  const auto meta = nlohmann::json::parse(testing::ReadText(tmp / "m" / "model.json"));
  EXPECT_EQ(meta["provenance"]["tool"], "handpose-train");
  EXPECT_EQ(meta["provenance"]["inputs"].size(), 1u);
}

TEST_F(Cli, BadInputsGiveExitCodes) {
  auto missing = Base("m");
  missing[1] = (tmp / "nope.h5").string();
  const auto r1 = testing::RunApp("handpose-train", missing);
  EXPECT_EQ(r1.exit_code, 2) << r1.err;
  auto bad_net = Base("m");
  bad_net[3] = "lstm";
  bad_net.erase(bad_net.begin() + 4, bad_net.begin() + 6);  // no --config
  const auto r2 = testing::RunApp("handpose-train", bad_net);
  EXPECT_EQ(r2.exit_code, 2);
  EXPECT_NE(r2.err.find("'lstm'"), std::string::npos) << r2.err;
  auto bad_val = Base("m");
  bad_val.insert(bad_val.end(), {"--val-subjects", "s9"});
  const auto r3 = testing::RunApp("handpose-train", bad_val);
  EXPECT_EQ(r3.exit_code, 2);
  EXPECT_NE(r3.err.find("'s9'"), std::string::npos) << r3.err;
  testing::WriteText(tmp / "junk.h5", "junk");
  auto junk = Base("m");
  junk[1] = (tmp / "junk.h5").string();
  const auto r4 = testing::RunApp("handpose-train", junk);
  EXPECT_EQ(r4.exit_code, 1);
  EXPECT_NE(r4.err.find("junk.h5"), std::string::npos) << r4.err;
}

TEST_F(Cli, InterruptThenResume) {
  auto args = Base("m");
  args.insert(args.end(), {"--interrupt-after-batches", "7"});
  const auto r1 = testing::RunApp("handpose-train", args);
  EXPECT_EQ(r1.exit_code, 130) << r1.err;
  auto resume = Base("m");
  resume.push_back("--resume");
  const auto r2 = testing::RunApp("handpose-train", resume);
  ASSERT_EQ(r2.exit_code, 0) << r2.err;
  EXPECT_TRUE(nlohmann::json::parse(r2.out)["resumed"].get<bool>());
  const auto r3 = testing::RunApp("handpose-train", Base("full"));
  ASSERT_EQ(r3.exit_code, 0) << r3.err;
  const auto data = testing::ToyGrasps({});
  const auto a = prediction::Predict(prediction::LoadTrainedModel(tmp / "m", "last"), data);
  const auto b = prediction::Predict(prediction::LoadTrainedModel(tmp / "full", "last"), data);
  EXPECT_EQ((a - b).cwiseAbs().maxCoeff(), 0.0f);
}

}  // namespace HANDPOSE_TEST_FILE_ID
}  // namespace
}  // namespace handpose
