// The grasp sample file: round trip, on-disk layout read back by h5py, window index
// ranges (never across trials, shorter at a trial's start) and the validation errors.
#include "handpose/io/grasp_samples.hpp"

#include <gtest/gtest.h>

#include "handpose/core/error.hpp"
#include "testing/testing.hpp"

namespace handpose::io {
namespace {
namespace HANDPOSE_TEST_FILE_ID {

// Two trials (5 and 3 frames) with tiny 2x3 images and 1x2 crops whose bytes encode the row.
GraspSamples Tiny(bool images, bool vr) {
  GraspSamples s;
  s.class_names = {"idle", "body", "neck"};
  s.trial_names = {"s1_o1_t0", "s2_o1_t1"};
  s.subject_names = {"s1", "s2"};
  s.object_names = {"o1"};
  const int n = 8;
  for (int i = 0; i < n; ++i) {
    const int t = i < 5 ? 0 : 1;
    const int f = t == 0 ? i : i - 5;
    s.label.push_back(f >= 2 ? 1 + t : 0);
    s.trial.push_back(t);
    s.subject.push_back(t);
    s.object.push_back(0);
    s.frame_index.push_back(f);
    s.touch_frame.push_back(t == 0 ? 3 : -1);
    s.time_s.push_back(f / 24.0);
  }
  if (images) {
    s.image_height = 2;
    s.image_width = 3;
    s.crop_height = 1;
    s.crop_width = 2;
    for (int i = 0; i < n; ++i)
      for (int k = 0; k < 18; ++k) s.image.push_back(static_cast<std::uint8_t>(10 * i + k));
    for (int i = 0; i < n; ++i)
      for (int k = 0; k < 6; ++k) s.hand_crop.push_back(static_cast<std::uint8_t>(200 - i - k));
  }
  s.gaze_rel.resize(n, 2);
  for (int i = 0; i < n; ++i) {
    s.gaze_rel(i, 0) = 1.5f * i;
    s.gaze_rel(i, 1) = -2.0f * i;
    s.gaze_valid.push_back(i == 3 ? 0 : 1);
  }
  s.gaze_rel(3, 0) = std::numeric_limits<float>::quiet_NaN();  // invalid rows may hold NaN
  if (vr) {
    s.vr_hand.setZero(n, kVrHandDims);
    s.vr_gaze.setZero(n, 3);
    for (int i = 0; i < n; ++i) {
      s.vr_hand(i, 23) = 0.01f * i;
      s.vr_gaze(i, 2) = 0.5f + i;
    }
  }
  s.provenance.tool = "grasp_samples_test";
  return s;
}

TEST(GraspSamples, RoundTripKeepsEveryField) {
  testing::TempDir tmp;
  const auto s = Tiny(true, true);
  WriteGraspSamples(tmp / "samples.h5", s);
  const auto r = ReadGraspSamples(tmp.path());  // a folder holding samples.h5
  EXPECT_EQ(r.class_names, s.class_names);
  EXPECT_EQ(r.trial_names, s.trial_names);
  EXPECT_EQ(r.label, s.label);
  EXPECT_EQ(r.frame_index, s.frame_index);
  EXPECT_EQ(r.touch_frame, s.touch_frame);
  EXPECT_EQ(r.time_s, s.time_s);
  EXPECT_EQ(r.image, s.image);
  EXPECT_EQ(r.hand_crop, s.hand_crop);
  EXPECT_EQ(r.image_width, 3);
  EXPECT_EQ(r.crop_height, 1);
  EXPECT_EQ(r.gaze_valid, s.gaze_valid);
  EXPECT_EQ(r.gaze_rel(7, 1), s.gaze_rel(7, 1));
  EXPECT_TRUE(std::isnan(r.gaze_rel(3, 0)));
  EXPECT_EQ(r.vr_hand, s.vr_hand);
  EXPECT_EQ(r.vr_gaze, s.vr_gaze);
  EXPECT_EQ(r.provenance.tool, "grasp_samples_test");

  const auto no_images = ReadGraspSamples(tmp / "samples.h5", {.images = false});
  EXPECT_FALSE(no_images.has_images());
  EXPECT_EQ(no_images.label, s.label);
}

TEST(GraspSamples, LayoutAsSeenByH5py) {
  HANDPOSE_REQUIRE_PYTHON_MODULE("h5py");
  testing::TempDir tmp;
  WriteGraspSamples(tmp / "s.h5", Tiny(true, false));
  const std::string script =
      "import h5py, sys\n"
      "f = h5py.File(sys.argv[1], 'r')\n"
      "img = f['frames/image']\n"
      "print(f.attrs['format'], f.attrs['format_version'], img.shape, int(img[4, 1, 2, 0]),\n"
      "      f['frames/gaze_rel'].shape, f['frames/gaze_rel'].attrs['units'],\n"
      "      float(f['frames/gaze_rel'][7, 1]), f['classes/names'].asstr()[2],\n"
      "      'vr_hand' in f['frames'])\n";
  testing::WriteText(tmp / "check.py", script);
  const auto out =
      testing::RunProcess({testing::DebianPython(), (tmp / "check.py").string(), (tmp / "s.h5").string()});
  ASSERT_EQ(out.exit_code, 0) << out.err;
  // Row 4, pixel (1, 2), channel 0 is byte 10*4 + (1*3 + 2)*3 = 55.
  EXPECT_EQ(out.out, "handpose.grasp_samples 1 (8, 2, 3, 3) 55 (8, 2) px -14.0 neck False\n");
}

TEST(GraspSamples, WindowsStayInsideTrialsAndShortenAtTheStart) {
  const auto s = Tiny(false, false);
  const auto w = Windows(s, 3);
  ASSERT_EQ(w.size(), 8u);
  EXPECT_EQ(w[0].begin, 0);  // first frame: window of one
  EXPECT_EQ(w[0].end, 1);
  EXPECT_EQ(w[1].begin, 0);
  EXPECT_EQ(w[4].begin, 2);  // full window [2, 5)
  EXPECT_EQ(w[4].end, 5);
  EXPECT_EQ(w[5].begin, 5);  // second trial starts afresh
  EXPECT_EQ(w[7].begin, 5);
  EXPECT_EQ(w[7].end, 8);
  const auto spans = TrialSpans(s);
  ASSERT_EQ(spans.size(), 2u);
  EXPECT_EQ(spans[1].begin, 5);
  EXPECT_EQ(spans[1].end, 8);
}

TEST(GraspSamples, SelectTrialsKeepsWholeTrialsAndNameTables) {
  const auto s = Tiny(true, true);
  const auto sub = SelectTrials(s, {false, true});
  ASSERT_EQ(sub.size(), 3);
  EXPECT_EQ(sub.trial_names, s.trial_names);
  EXPECT_EQ(sub.trial[0], 1);
  EXPECT_EQ(sub.image[0], 50);
  EXPECT_EQ(sub.gaze_rel(2, 0), s.gaze_rel(7, 0));
  EXPECT_EQ(sub.vr_gaze(0, 2), s.vr_gaze(5, 2));
  EXPECT_NO_THROW(ValidateGraspSamples(sub));
}

void ExpectInputError(const GraspSamples& s, const std::string& part) {
  testing::ExpectInputError([&] { ValidateGraspSamples(s); }, {part});
}

TEST(GraspSamples, RejectsInconsistentData) {
  auto s = Tiny(true, true);
  s.label[2] = 3;
  ExpectInputError(s, "/frames/label row 2");
  s = Tiny(true, true);
  s.frame_index[6] = 0;
  ExpectInputError(s, "/frames/frame_index row 6");
  s = Tiny(true, true);
  s.time_s[2] = -1.0;
  ExpectInputError(s, "time going forward");
  s = Tiny(true, true);
  s.trial[7] = 0;
  s.subject[7] = 0;
  ExpectInputError(s, "contiguous");
  s = Tiny(true, true);
  s.gaze_rel(2, 1) = std::numeric_limits<float>::infinity();
  ExpectInputError(s, "/frames/gaze_rel row 2");
  s = Tiny(true, true);
  s.image.pop_back();
  ExpectInputError(s, "/frames/image");
  s = Tiny(true, true);
  s.vr_hand(1, 1) = std::numeric_limits<float>::quiet_NaN();
  ExpectInputError(s, "/frames/vr_hand row 1");
  s = Tiny(true, true);
  s.subject[4] = 1;
  ExpectInputError(s, "one subject per trial");
}

TEST(GraspSamples, ReadErrorsNameTheFile) {
  testing::TempDir tmp;
  EXPECT_THROW(ReadGraspSamples(tmp.path()), IoError);  // folder without samples.h5
  testing::WriteText(tmp / "bad.h5", "not hdf5");
  try {
    ReadGraspSamples(tmp / "bad.h5");
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("bad.h5"), std::string::npos) << e.what();
  }
}

}  // namespace HANDPOSE_TEST_FILE_ID
}  // namespace
}  // namespace handpose::io
