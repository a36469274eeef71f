// Grasp annotations and object boxes: valid files and every validation error.
#include "handpose/io/annotations.hpp"

#include <gtest/gtest.h>

#include "handpose/core/error.hpp"
#include "testing/testing.hpp"

namespace handpose::io {
namespace {
namespace HANDPOSE_TEST_FILE_ID {

namespace fs = std::filesystem;

template <typename F>
void ExpectInputError(F&& f, const fs::path& file, const std::string& n1, const std::string& n2) {
  testing::ExpectInputError(std::forward<F>(f), {file.string(), n1, n2});
}

TEST(GraspAnnotations, SecondsWithNamesAndIds) {
  testing::TempDir tmp;
  testing::WriteText(tmp / "a.csv",
                     "trial,grasp,begin_s,touch_s,end_s\n"
                     "s1_o1,Body Normal,1.0,1.6,3.0\n"
                     "s1_o1,5,4.0,,6.5\n"
                     "s1_o2,top-precision,0.5,0.9,2.0\n");
  const auto set = ReadGraspAnnotations(tmp / "a.csv");
  EXPECT_EQ(set.unit, AnnotationUnit::kSeconds);
  ASSERT_EQ(set.items.size(), 3u);
  EXPECT_EQ(set.items[0].grasp_id, 1);
  EXPECT_EQ(set.items[0].grasp_name, "body_normal");
  ASSERT_TRUE(set.items[0].touch.has_value());
  EXPECT_DOUBLE_EQ(*set.items[0].touch, 1.6);
  EXPECT_EQ(set.items[1].grasp_name, "top_wrapping");
  EXPECT_FALSE(set.items[1].touch.has_value());
  EXPECT_EQ(set.items[2].grasp_id, 4);
  EXPECT_EQ(set.items[2].line, 4u);
}

TEST(GraspAnnotations, FramesAndCustomNames) {
  testing::TempDir tmp;
  testing::WriteText(tmp / "f.csv", "trial,grasp,begin_frame,touch_frame,end_frame\nt,pinch,10,20,30\nt,power,31,40,59\n");
  AnnotationReadOptions o;
  o.grasp_names = {"pinch", "power"};
  o.recording_length = 60;
  const auto set = ReadGraspAnnotations(tmp / "f.csv", o);
  EXPECT_EQ(set.unit, AnnotationUnit::kFrames);
  EXPECT_EQ(set.items[1].grasp_id, 2);
  EXPECT_DOUBLE_EQ(set.items[1].end, 59);
  o.recording_length = 59;  // frame 59 no longer exists
  ExpectInputError([&] { ReadGraspAnnotations(tmp / "f.csv", o); }, tmp / "f.csv", "line 3", "inside the recording");
}

TEST(GraspAnnotations, ValidationErrorsNameFileAndRow) {
  testing::TempDir tmp;
  const std::string h = "trial,grasp,begin_s,touch_s,end_s\n";
  const auto write = [&](const char* name, const std::string& body) {
    testing::WriteText(tmp / name, body);
    return tmp / name;
  };
  auto p = write("unknown.csv", h + "t,body normal,1,2,3\nt,sideways,4,5,6\n");
  ExpectInputError([&] { ReadGraspAnnotations(p); }, p, "line 3", "'sideways'");
  p = write("order.csv", h + "t,1,1,4,3\n");
  ExpectInputError([&] { ReadGraspAnnotations(p); }, p, "line 2", "begin <= touch <= end");
  p = write("id.csv", h + "t,6,1,2,3\n");
  ExpectInputError([&] { ReadGraspAnnotations(p); }, p, "line 2", "grasp id in 1..5");
  p = write("outside.csv", h + "t,1,1,2,3\nt,2,5,6,12.5\n");
  AnnotationReadOptions o;
  o.recording_length = 12.0;
  ExpectInputError([&] { ReadGraspAnnotations(p, o); }, p, "line 3", "end 12.5 s");
  p = write("overlap.csv", h + "t,1,1,2,3\nu,1,1,2,3\nt,2,2.5,2.7,4\n");
  ExpectInputError([&] { ReadGraspAnnotations(p); }, p, "line 4", "do not overlap");
  p = write("nocol.csv", "trial,grasp,begin_s,end_s\nt,1,1,3\n");
  ExpectInputError([&] { ReadGraspAnnotations(p); }, p, "header", "touch_s");
  p = write("nounit.csv", "trial,grasp,begin,touch,end\nt,1,1,2,3\n");
  ExpectInputError([&] { ReadGraspAnnotations(p); }, p, "header", "begin_frame");
  p = write("frac.csv", "trial,grasp,begin_frame,touch_frame,end_frame\nt,1,1.5,2,3\n");
  ExpectInputError([&] { ReadGraspAnnotations(p); }, p, "line 2", "an integer");
  p = write("num.csv", h + "t,1,one,2,3\n");
  ExpectInputError([&] { ReadGraspAnnotations(p); }, p, "line 2", "begin_s");
}

TEST(ObjectBoxes, ReadSortFindAndValidate) {
  testing::TempDir tmp;
  testing::WriteText(tmp / "b.csv",
                     "frame,x,y,w,h,object\n"
                     "3,10,20,30,40,bottle\n"
                     "1,100,200,50,60,bottle\n"
                     "1,0,0,10,10,cup\n");
  ObjectBoxReadOptions o;
  o.frame_width_px = 1280;
  o.frame_height_px = 960;
  o.num_frames = 10;
  const auto t = ReadObjectBoxes(tmp / "b.csv", o);
  ASSERT_EQ(t.boxes.size(), 3u);
  EXPECT_EQ(t.boxes[0].frame, 1);
  ASSERT_NE(t.Find(1, "bottle"), nullptr);
  EXPECT_DOUBLE_EQ(t.Find(1, "bottle")->x_px, 100);
  EXPECT_DOUBLE_EQ(t.Find(3, "bottle")->h_px, 40);
  EXPECT_EQ(t.Find(2, "bottle"), nullptr);
  EXPECT_EQ(t.Find(3, "cup"), nullptr);

  const auto write = [&](const char* name, const std::string& body) {
    testing::WriteText(tmp / name, body);
    return tmp / name;
  };
  auto p = write("dup.csv", "frame,x,y,w,h\n1,0,0,5,5\n2,0,0,5,5\n1,1,1,5,5\n");
  ExpectInputError([&] { ReadObjectBoxes(p); }, p, "line 4", "first at line 2");
  p = write("outside.csv", "frame,x,y,w,h\n1,1250,0,50,5\n");
  ExpectInputError([&] { ReadObjectBoxes(p, o); }, p, "line 2", "inside the 1280x960 px frame");
  p = write("neg.csv", "frame,x,y,w,h\n1,0,0,-5,5\n");
  ExpectInputError([&] { ReadObjectBoxes(p); }, p, "line 2", "positive box width");
  p = write("late.csv", "frame,x,y,w,h\n10,0,0,5,5\n");
  ExpectInputError([&] { ReadObjectBoxes(p, o); }, p, "line 2", "< 10");
  p = write("frame.csv", "frame,x,y,w,h\n-1,0,0,5,5\n");
  ExpectInputError([&] { ReadObjectBoxes(p); }, p, "line 2", "frame index >= 0");
  p = write("cols.csv", "frame,x,y,width,h\n1,0,0,5,5\n");
  ExpectInputError([&] { ReadObjectBoxes(p); }, p, "header", "'w'");
  p = write("nan.csv", "frame,x,y,w,h\n1,nan,0,5,5\n");
  ExpectInputError([&] { ReadObjectBoxes(p); }, p, "line 2", "finite number");
}

}  // namespace HANDPOSE_TEST_FILE_ID
}  // namespace
}  // namespace handpose::io
