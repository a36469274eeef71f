// The ONNX Runtime client of the export tests: runs an ONNX file in npm's onnxruntime-node
// (tests/export/onnx_run.js) on float32 inputs given as {"name": {"dims", "data"}} JSON.
// Tests skip with a message when node or the package is not installed.
#pragma once

#include <cstdlib>
#include <filesystem>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "testing/testing.hpp"

namespace handpose::exporter {

inline std::filesystem::path NodeModules() {
  if (const char* env = std::getenv("HANDPOSE_NODE_MODULES")) return env;
  return testing::SourceDir() / "build/npm/node_modules";
}

#define REQUIRE_ONNXRUNTIME_NODE()                                                                          \
  do {                                                                                                     \
    if (testing::RunProcess({"/usr/bin/env", "node", "--version"}).exit_code != 0)                           \
      GTEST_SKIP() << "node not installed; skipping the ONNX Runtime client";                              \
    if (!std::filesystem::exists(NodeModules() / "onnxruntime-node"))                                      \
      GTEST_SKIP() << "onnxruntime-node not installed in " << NodeModules()                                 \
                   << " (npm install --ignore-scripts --prefix build/npm onnxruntime-node@1.31.1); skipping"; \
  } while (0)

inline nlohmann::json RunOrt(const std::filesystem::path& model, const nlohmann::json& inputs, const testing::TempDir& dir) {
  testing::WriteText(dir / "inputs.json", inputs.dump());
  const std::string cmd = "NODE_PATH=" + NodeModules().string() + " node " +
                          (testing::SourceDir() / "tests/export/onnx_run.js").string() + " " + model.string() + " " +
                          (dir / "inputs.json").string() + " " + (dir / "out.json").string();
  const auto r = testing::RunProcess({"/bin/sh", "-c", cmd});
  EXPECT_EQ(r.exit_code, 0) << r.err;
  return nlohmann::json::parse(testing::ReadText(dir / "out.json"));
}

}  // namespace handpose::exporter
