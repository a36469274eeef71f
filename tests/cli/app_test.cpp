// Runs the demo tool as a real process and checks exit codes, messages and
// the --json summary.
#include <cstdlib>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "testing/testing.hpp"

namespace handpose {
namespace {
namespace HANDPOSE_TEST_FILE_ID {

using testing::ProcessResult;

ProcessResult Demo(std::vector<std::string> args) {
  const char* exe = std::getenv("HANDPOSE_CLI_DEMO");
  std::vector<std::string> argv{exe ? exe : "handpose-cli-demo"};
  argv.insert(argv.end(), args.begin(), args.end());
  return testing::RunProcess(argv);
}

// Errors are exactly one line on stderr, with no C++ runtime noise.
void ExpectOneLineError(const ProcessResult& r, const std::string& needle) {
  EXPECT_NE(r.err.find("error: "), std::string::npos) << r.err;
  EXPECT_NE(r.err.find(needle), std::string::npos) << r.err;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  EXPECT_EQ(r.err.find("terminate called"), std::string::npos);
}

class CliApp : public ::testing::Test {
 protected:
  void SetUp() override { testing::WriteText(data_, "x"); }
  testing::TempDir tmp_;
  std::string data_ = (tmp_ / "in.h5").string();
};

TEST_F(CliApp, HelpShowsExampleAndExitsZero) {
  auto r = Demo({"--help"});
  EXPECT_EQ(r.exit_code, 0);
  EXPECT_NE(r.out.find("Example:"), std::string::npos);
  EXPECT_NE(r.out.find("handpose-demo --data in.h5 --epochs 3"), std::string::npos);
  EXPECT_NE(r.out.find("--config"), std::string::npos);
  EXPECT_NE(r.out.find("--threads"), std::string::npos);
}

TEST_F(CliApp, MissingRequiredOptionIsUsageError) {
  auto r = Demo({"--epochs", "3"});
  EXPECT_EQ(r.exit_code, 2);
  ExpectOneLineError(r, "--data");
}

TEST_F(CliApp, MissingInputFileIsUsageError) {
  auto r = Demo({"--data", (tmp_ / "nope.h5").string()});
  EXPECT_EQ(r.exit_code, 2);
  ExpectOneLineError(r, "nope.h5");
}

TEST_F(CliApp, JsonSummaryIsOneObjectOnStdout) {
  auto r = Demo({"--data", data_, "--epochs", "7", "--json", "--threads", "2", "--folds", "1", "3"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_TRUE(j["ok"].get<bool>());
  EXPECT_EQ(j["epochs"], 7);
  EXPECT_EQ(j["threads"], 2);
  EXPECT_EQ(j["folds"], nlohmann::json::array({1, 3}));
  EXPECT_EQ(j["outputs"]["model"], "model.h5");
  EXPECT_EQ(j["tool"], "handpose-demo");
  EXPECT_FALSE(j["git_commit"].get<std::string>().empty());
}

TEST_F(CliApp, ConfigFileSetsOptionsAndCommandLineWins) {
  const auto cfg = tmp_ / "run.toml";
  testing::WriteText(cfg, "data = \"" + data_ + "\"\nepochs = 12\nrate = 0.5\nfolds = [2, 4]\nlog_level = \"warn\"\n");
  auto r = Demo({"--config", cfg.string(), "--rate", "0.25", "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["epochs"], 12);
  EXPECT_DOUBLE_EQ(j["rate"].get<double>(), 0.25);
  EXPECT_EQ(j["folds"], nlohmann::json::array({2, 4}));
  // The merged config recorded for provenance holds both sources.
  const std::string merged = j["config_toml"];
  EXPECT_NE(merged.find("epochs=12"), std::string::npos) << merged;
  EXPECT_NE(merged.find("rate=0.25"), std::string::npos) << merged;
}

TEST_F(CliApp, MisspeltConfigKeyIsAnError) {
  const auto cfg = tmp_ / "typo.toml";
  testing::WriteText(cfg, "data = \"" + data_ + "\"\nepochz = 12\n");
  auto r = Demo({"--config", cfg.string()});
  EXPECT_EQ(r.exit_code, 2);
  ExpectOneLineError(r, "unknown key 'epochz'");
  EXPECT_NE(r.err.find("did you mean 'epochs'"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("typo.toml"), std::string::npos) << r.err;
}

TEST_F(CliApp, InvalidTomlNamesLine) {
  const auto cfg = tmp_ / "bad.toml";
  testing::WriteText(cfg, "epochs = 3\nrate = = 2\n");
  auto r = Demo({"--config", cfg.string(), "--data", data_});
  EXPECT_EQ(r.exit_code, 2);
  ExpectOneLineError(r, "bad.toml:2");
}

TEST_F(CliApp, RuntimeErrorsExitOneWithOneLine) {
  for (const std::string kind : {"input", "io", "std"}) {
    auto r = Demo({"--data", data_, "--fail", kind});
    EXPECT_EQ(r.exit_code, 1) << kind;
    ExpectOneLineError(r, kind == "input" ? "line 3: expected a number, got 'abc'" : kind == "io" ? "disk full" : "vector::at");
  }
}

TEST_F(CliApp, UsageErrorFromCommandExitsTwo) {
  auto r = Demo({"--data", data_, "--fail", "usage"});
  EXPECT_EQ(r.exit_code, 2);
  ExpectOneLineError(r, "conflict");
}

TEST_F(CliApp, FailureWithJsonStillPrintsObject) {
  auto r = Demo({"--data", data_, "--fail", "io", "--json"});
  EXPECT_EQ(r.exit_code, 1);
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_FALSE(j["ok"].get<bool>());
  EXPECT_NE(j["error"].get<std::string>().find("disk full"), std::string::npos);
}

TEST_F(CliApp, SigintStopsCleanly) {
  auto r = Demo({"--data", data_, "--fail", "interrupt"});
  EXPECT_EQ(r.exit_code, 130);
  ExpectOneLineError(r, "interrupted");
}

TEST_F(CliApp, ProgressLinesWhenNotATty) {
  auto r = Demo({"--data", data_, "--work-seconds", "2.6"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.err.find("demo work: "), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("steps/s"), std::string::npos) << r.err;
  EXPECT_EQ(r.err.find('\r'), std::string::npos) << "no bar redraws in a log file";
  auto quiet = Demo({"--data", data_, "--work-seconds", "2.6", "--quiet"});
  EXPECT_EQ(quiet.err, "");
}

TEST_F(CliApp, SubcommandsTakeRootLevelAndSectionKeys) {
  const auto cfg = tmp_ / "multi.toml";
  testing::WriteText(cfg, "seed = 9\n[eval]\ndata = \"" + data_ + "\"\nepochs = 5\n");
  auto r = Demo({"multi", "eval", "--config", cfg.string(), "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["epochs"], 5);
  EXPECT_EQ(j["seed"], 9);
  EXPECT_EQ(j["tool"], "handpose-demo-multi eval");

  testing::WriteText(cfg, "[eval]\ndata = \"" + data_ + "\"\nepocs = 5\n");
  auto typo = Demo({"multi", "eval", "--config", cfg.string()});
  EXPECT_EQ(typo.exit_code, 2);
  ExpectOneLineError(typo, "unknown key 'epocs'");

  testing::WriteText(cfg, "[train]\nepochs = 5\n");
  auto wrong_section = Demo({"multi", "eval", "--data", data_, "--config", cfg.string()});
  EXPECT_EQ(wrong_section.exit_code, 2);
  ExpectOneLineError(wrong_section, "[train]");
}

TEST_F(CliApp, MissingSubcommandIsUsageError) {
  auto r = Demo({"multi"});
  EXPECT_EQ(r.exit_code, 2);
}

}  // namespace HANDPOSE_TEST_FILE_ID
}  // namespace
}  // namespace handpose
