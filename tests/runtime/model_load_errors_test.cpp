// hp_model_load on paths that are not model files: a directory is an I/O error
// naming the path (it was HP_ERR_INTERNAL with a libstdc++ message and no path).
#include <string>

#include <gtest/gtest.h>

#include "handpose_runtime.h"
#include "testing/testing.hpp"

namespace {
namespace HANDPOSE_TEST_FILE_ID {

TEST(ModelLoadErrors, ADirectoryIsAnIoErrorNamingThePath) {
  handpose::testing::TempDir dir;
  hp_model* model = nullptr;
  EXPECT_EQ(hp_model_load(dir.path().c_str(), &model), HP_ERR_IO);
  EXPECT_EQ(model, nullptr);
  const std::string error = hp_last_error();
  EXPECT_NE(error.find(dir.path().string()), std::string::npos) << error;
  EXPECT_NE(error.find("is a directory"), std::string::npos) << error;
}

}  // namespace HANDPOSE_TEST_FILE_ID
}  // namespace
