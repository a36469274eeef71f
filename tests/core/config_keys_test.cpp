#include "handpose/core/config_keys.hpp"

#include <string>

#include <gtest/gtest.h>

#include "handpose/core/error.hpp"

namespace handpose {
namespace {
namespace HANDPOSE_TEST_FILE_ID {

std::string UnknownKeyMessage(const std::string& key) {
  try {
    ThrowUnknownKey("recording.toml: [gaze]", key, {"time_column", "x_column", "y_column"}, 3);
  } catch (const ConfigError& e) {
    return e.what();
  }
  ADD_FAILURE() << "ThrowUnknownKey returned";
  return {};
}

TEST(UnknownConfigKey, NamesTheKeyTheLineAndTheNearMiss) {
  EXPECT_EQ(UnknownKeyMessage("time_colum"),
            "recording.toml: [gaze]: unknown key 'time_colum' (line 3; did you mean 'time_column'?; "
            "known: time_column, x_column, y_column)");
}

// Found by the gaze_descriptor fuzz target (tests/fuzz/regressions/gaze_descriptor): the key is
// file content, and a 1,000-character key made a 1,122-character message.
TEST(UnknownConfigKey, AHugeKeyIsQuotedWithTheReadersBound) {
  const std::string key = "time_colum" + std::string(5000, 'F') + "\x01";
  const std::string message = UnknownKeyMessage(key);
  EXPECT_LT(message.size(), 300u) << message;
  EXPECT_NE(message.find("'time_columFFFF"), std::string::npos) << message;
  EXPECT_NE(message.find("... (5011 bytes)'"), std::string::npos) << message;
  EXPECT_NE(message.find("known: time_column, x_column, y_column"), std::string::npos) << message;
}

}  // namespace HANDPOSE_TEST_FILE_ID
}  // namespace
}  // namespace handpose
