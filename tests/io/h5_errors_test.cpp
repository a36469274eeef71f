// Bad HDF5 input gets an InputError/IoError naming the file, the dataset and what was
// expected, never an HDF5 stack dump; an uncommitted writer leaves nothing behind.
#include <H5Cpp.h>

#include <fstream>

#include <gtest/gtest.h>

#include "handpose/core/error.hpp"
#include "handpose/io/h5_file.hpp"
#include "testing/testing.hpp"

namespace handpose::io {
namespace {
namespace HANDPOSE_TEST_FILE_ID {

constexpr const char* kKind = "handpose.session";

// Runs `f`, expects exception E and returns its message; also checks that HDF5 printed nothing.
template <typename E, typename F>
std::string MessageOf(F&& f) {
  ::testing::internal::CaptureStderr();
  std::string message;
  try {
    f();
    ADD_FAILURE() << "no exception thrown";
  } catch (const E& e) {
    message = e.what();
  } catch (const std::exception& e) {
    ADD_FAILURE() << "wrong exception type: " << e.what();
  }
  EXPECT_EQ(::testing::internal::GetCapturedStderr(), "") << "HDF5 printed its error stack";
  return message;
}

#define EXPECT_HAS(text, part) \
  EXPECT_NE(std::string(text).find(part), std::string::npos) << "missing '" << (part) << "' in: " << (text)

class H5Errors : public ::testing::Test {
 protected:
  void SetUp() override {
    path_ = (tmp_ / "session.h5").string();
    H5Writer w(path_, kKind, 2);
    Eigen::MatrixXd touch(4, 9);  // One column short of the 10 a session needs.
    touch.setConstant(1.5);
    w.WriteMatrix("touch_in", touch, "mm");
    w.WriteMatrix("pose", Eigen::MatrixXd::Zero(4, 3));
    w.WriteMatrix("contact_id", Eigen::MatrixXi::Zero(4, 5));
    w.WriteVector<std::int64_t>("trial", {1, 1, 2, 2});
    w.WriteVector<std::int8_t>("flags", {-1, 0, 1});
    w.WriteVector<std::uint8_t>("bytes", {0, 255});
    w.WriteVector<double>("time_s", {0, 1, 2, 3}, "s");
    w.WriteStrings("dof_names", {"a", "b", "c"});
    w.SetAttr("/", "label", "x");
    w.Commit();
  }
  testing::TempDir tmp_;
  std::string path_;
};

TEST_F(H5Errors, WrongFormatKind) {
  const auto msg = MessageOf<InputError>([&] { H5Reader(path_, "handpose.predictions", 2); });
  EXPECT_HAS(msg, path_);
  EXPECT_HAS(msg, "format");
  EXPECT_HAS(msg, "'handpose.predictions'");
  EXPECT_HAS(msg, "'handpose.session'");
}

TEST_F(H5Errors, FutureVersion) {
  const auto msg = MessageOf<InputError>([&] { H5Reader(path_, kKind, 1); });
  EXPECT_HAS(msg, path_);
  EXPECT_HAS(msg, "format_version");
  EXPECT_HAS(msg, "version <= 1");
  EXPECT_HAS(msg, "written by a newer handpose");
  H5Reader ok(path_, kKind, 2);  // The version it was written with is fine.
  EXPECT_EQ(ok.format_version(), 2);
}

TEST_F(H5Errors, WrongColumnsRankAndSize) {
  H5Reader r(path_, kKind, 2);
  auto msg = MessageOf<InputError>([&] { r.ReadMatrixD("touch_in", 10); });
  EXPECT_HAS(msg, path_ + ": /touch_in: expected shape (N, 10), got shape (4, 9)");
  msg = MessageOf<InputError>([&] { r.ReadMatrixD("time_s"); });
  EXPECT_HAS(msg, "/time_s: expected a 2-D dataset (rows, cols), got shape (4,)");
  msg = MessageOf<InputError>([&] { r.ReadVector<double>("pose"); });
  EXPECT_HAS(msg, "/pose: expected a 1-D dataset, got shape (4, 3)");
  msg = MessageOf<InputError>([&] { r.ReadVector<double>("time_s", 5); });
  EXPECT_HAS(msg, "/time_s: expected shape (5,), got shape (4,)");
  msg = MessageOf<InputError>([&] { r.ReadArray<double>("pose", {-1, 4}); });
  EXPECT_HAS(msg, "/pose: expected shape (any, 4), got shape (4, 3)");
  msg = MessageOf<InputError>([&] { r.ReadScalar("time_s"); });
  EXPECT_HAS(msg, "expected a scalar");
}

TEST_F(H5Errors, WrongOrMissingUnits) {
  H5Reader r(path_, kKind, 2);
  auto msg = MessageOf<InputError>([&] { r.ReadMatrixD("touch_in", 9, "in"); });
  EXPECT_HAS(msg, path_ + ": /touch_in: expected units 'in', got units 'mm'");
  msg = MessageOf<InputError>([&] { r.ReadMatrixD("pose", -1, "rad"); });
  EXPECT_HAS(msg, "/pose: expected units 'rad', got no units attribute");
  EXPECT_NO_THROW(r.ReadMatrixD("touch_in", 9, "mm"));
}

TEST_F(H5Errors, WrongDtype) {
  H5Reader r(path_, kKind, 2);
  auto msg = MessageOf<InputError>([&] { r.ReadMatrixD("contact_id"); });
  EXPECT_HAS(msg, path_ + ": /contact_id: expected a floating-point dtype, got int32");
  msg = MessageOf<InputError>([&] { r.ReadMatrixI("pose"); });
  EXPECT_HAS(msg, "/pose: expected an integer dtype that fits int32, got float64");
  msg = MessageOf<InputError>([&] { r.ReadVector<std::int32_t>("trial"); });  // Would truncate.
  EXPECT_HAS(msg, "/trial: expected an integer dtype that fits int32, got int64");
  msg = MessageOf<InputError>([&] { r.ReadVector<std::uint8_t>("flags"); });  // Sign lost.
  EXPECT_HAS(msg, "got int8");
  msg = MessageOf<InputError>([&] { r.ReadVector<std::int8_t>("bytes"); });  // 255 overflows.
  EXPECT_HAS(msg, "got uint8");
  EXPECT_EQ(r.ReadVector<std::int16_t>("bytes"), (std::vector<std::int16_t>{0, 255}));
  msg = MessageOf<InputError>([&] { r.ReadVector<double>("dof_names"); });
  EXPECT_HAS(msg, "got string");
  msg = MessageOf<InputError>([&] { r.ReadStrings("time_s"); });
  EXPECT_HAS(msg, "/time_s: expected a string dataset, got float64");
  msg = MessageOf<InputError>([&] { r.ReadAttrDouble("/", "label"); });
  EXPECT_HAS(msg, "/ attribute 'label': expected a floating-point dtype, got string");
  msg = MessageOf<InputError>([&] { r.ReadAttrString("/", "format_version"); });
  EXPECT_HAS(msg, "expected a string, got int64");
}

TEST_F(H5Errors, MissingDatasetOrAttribute) {
  H5Reader r(path_, kKind, 2);
  auto msg = MessageOf<InputError>([&] { r.ReadMatrixD("wrist_cm", 3, "cm"); });
  EXPECT_HAS(msg, path_ + ": /wrist_cm: expected a dataset, got none (present in /:");
  EXPECT_HAS(msg, "touch_in");  // The listing helps spot a typo.
  msg = MessageOf<InputError>([&] { r.ReadMatrixD("sync/offset_s"); });
  EXPECT_HAS(msg, "/sync/offset_s: expected a dataset, got none");
  msg = MessageOf<InputError>([&] { r.ReadAttrString("/", "subject"); });
  EXPECT_HAS(msg, path_ + ": / attribute 'subject': expected the attribute to be present");
  msg = MessageOf<InputError>([&] { r.ReadProvenance(); });
  EXPECT_HAS(msg, "/provenance: expected a provenance group, got none");
  msg = MessageOf<InputError>([&] { r.List("pose"); });
  EXPECT_HAS(msg, "/pose: expected a group");
}

TEST_F(H5Errors, TruncatedFile) {
  // A file with enough data that half of it cuts into the dataset region.
  const auto big = (tmp_ / "big.h5").string();
  {
    H5Writer w(big, kKind, 1);
    w.WriteMatrix("pose", Eigen::MatrixXd::Random(20'000, 10));
    w.Commit();
  }
  const auto size = std::filesystem::file_size(big);
  for (const std::uintmax_t keep : {size / 2, std::uintmax_t{600}, std::uintmax_t{16}}) {
    std::filesystem::resize_file(big, keep);
    const auto msg = MessageOf<InputError>([&] {
      H5Reader r(big, kKind, 1);
      r.ReadMatrixD("pose");
    });
    EXPECT_HAS(msg, big);
  }
}

TEST_F(H5Errors, GarbageEmptyAndForeignFiles) {
  const auto garbage = (tmp_ / "garbage.h5").string();
  testing::WriteText(garbage, "time,x,y\n0.0,1,2\nthis is a CSV, not HDF5\n");
  auto msg = MessageOf<InputError>([&] { H5Reader(garbage, kKind, 1); });
  EXPECT_HAS(msg, garbage + ": expected an HDF5 file (handpose.session), got no HDF5 signature");
  const auto empty = (tmp_ / "empty.h5").string();
  testing::WriteText(empty, "");
  msg = MessageOf<InputError>([&] { H5Reader(empty, kKind, 1); });
  EXPECT_HAS(msg, empty);
  // Valid HDF5 written by something else: no `format` attribute.
  const auto foreign = (tmp_ / "foreign.h5").string();
  { H5::H5File f(foreign, H5F_ACC_TRUNC); }
  msg = MessageOf<InputError>([&] { H5Reader(foreign, kKind, 1); });
  EXPECT_HAS(msg, foreign + ": root attribute 'format': expected 'handpose.session', got none");
}

TEST_F(H5Errors, MissingFileIsIoError) {
  const auto missing = (tmp_ / "nope" / "missing.h5").string();
  auto msg = MessageOf<IoError>([&] { H5Reader(missing, kKind, 1); });
  EXPECT_HAS(msg, missing);
  msg = MessageOf<IoError>([&] { H5Reader(tmp_.path(), kKind, 1); });
  EXPECT_HAS(msg, "is a directory");
}

TEST(H5Writer, UncommittedLeavesNoFile) {
  testing::TempDir tmp;
  const auto path = tmp / "out" / "never.h5";
  {
    H5Writer w(path, kKind, 1);
    w.WriteMatrix("pose", Eigen::MatrixXd::Ones(3, 3));
    // Something failed before Commit(): the writer goes out of scope.
  }
  EXPECT_FALSE(std::filesystem::exists(path));
  EXPECT_TRUE(std::filesystem::is_empty(path.parent_path()));  // The temporary is gone too.
  // An exception thrown through the writer behaves the same.
  try {
    H5Writer w(path, kKind, 1);
    w.WriteVector<double>("x", {1.0});
    w.WriteVector<double>("x", {1.0});
  } catch (const Error&) {
  }
  EXPECT_FALSE(std::filesystem::exists(path));
  EXPECT_TRUE(std::filesystem::is_empty(path.parent_path()));
}

}  // namespace HANDPOSE_TEST_FILE_ID
}  // namespace
}  // namespace handpose::io
