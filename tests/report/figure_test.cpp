#include "handpose/report/figure.hpp"

#include <cmath>

#include <gtest/gtest.h>

#include "handpose/core/error.hpp"
#include "testing/testing.hpp"

namespace handpose::report {
namespace {
namespace HANDPOSE_TEST_FILE_ID {

TEST(Figure, LineFigureRendersPngOfRequestedSizeAndSvg) {
  testing::TempDir tmp;
  LineFigure f;
  f.title = "wrist yaw_deg";
  f.x_label = "time (s)";
  f.y_label = "yaw (deg)";
  for (int s = 0; s < 2; ++s) {
    Series series;
    series.name = s ? "quadratic" : "ground truth";
    for (int i = 0; i < 50; ++i) {
      series.x.push_back(i * 0.02);
      series.y.push_back(std::sin(i * 0.1 + s));
    }
    f.series.push_back(series);
  }
  f.vertical_lines = {0.5};
  f.width_px = 640;
  f.height_px = 400;
  const auto out = WriteFigure(f, tmp.path(), "fig_with_underscores");
  ASSERT_EQ(out.size(), 2u);
  const PngInfo png = ReadPngInfo(out[0]);
  EXPECT_TRUE(png.valid);
  EXPECT_EQ(png.width, 640);
  EXPECT_EQ(png.height, 400);
  // A blank plot compresses to a few kB; two curves, labels and a grid do not.
  EXPECT_GT(std::filesystem::file_size(out[0]), 8000u);
  const std::string svg = testing::ReadText(out[1]);
  EXPECT_NE(svg.find("<svg"), std::string::npos);
  EXPECT_NE(svg.find("quadratic"), std::string::npos);
  EXPECT_TRUE(std::filesystem::exists(tmp / "fig_with_underscores.gp"));
  EXPECT_TRUE(std::filesystem::exists(tmp / "fig_with_underscores.dat"));
}

TEST(Figure, HeatmapWithLabels) {
  testing::TempDir tmp;
  HeatmapFigure f;
  f.title = "confusion";
  f.values = {{0.9, 0.1}, {0.2, 0.8}};
  f.x_tick_labels = {"idle", "grasp 1"};
  f.y_tick_labels = {"idle", "grasp 1"};
  f.annotate = true;
  f.z_min = 0;
  f.z_max = 1;
  const auto out = WriteFigure(f, tmp.path(), "cm");
  const PngInfo png = ReadPngInfo(out[0]);
  EXPECT_TRUE(png.valid);
  EXPECT_EQ(png.width, 800);
  EXPECT_NE(testing::ReadText(out[1]).find("0.90"), std::string::npos);
}

TEST(Figure, EmptyFigureIsAnError) {
  testing::TempDir tmp;
  EXPECT_THROW(WriteFigure(LineFigure{}, tmp.path(), "x"), handpose::Error);
  EXPECT_FALSE(std::filesystem::exists(tmp / "x.png"));
}

TEST(Figure, PngInfoRejectsNonPng) {
  testing::TempDir tmp;
  testing::WriteText(tmp / "a.png", "GIF89a not a png at all....");
  EXPECT_FALSE(ReadPngInfo(tmp / "a.png").valid);
}

}  // namespace HANDPOSE_TEST_FILE_ID
}  // namespace
}  // namespace handpose::report
