#include "handpose/report/table.hpp"

#include <cmath>

#include <gtest/gtest.h>

#include "testing/testing.hpp"

namespace handpose::report {
namespace {
namespace HANDPOSE_TEST_FILE_ID {

Table Sample() {
  Table t;
  t.caption = "Wrist error";
  t.label = "tab:x";
  t.header = {"Method", "Mean", "SEM"};
  t.AddRow({"Linear", "2.6419", "0.0240"});
  t.AddRow({"Quadratic_2", "2.3664", "0.0429"});
  return t;
}

TEST(Table, MarkdownBoldsBestPerColumn) {
  Table t = Sample();
  t.BoldBestPerColumn(1);
  EXPECT_EQ(t.ToMarkdown(),
            "Wrist error\n\n| Method | Mean | SEM |\n|---|---:|---:|\n| Linear | 2.6419 | 0.0240 |\n"
            "| Quadratic_2 | **2.3664** | 0.0429 |\n");
}

TEST(Table, BestPerRowIgnoresTextAndHandlesLargerIsBetter) {
  Table t;
  t.header = {"", "a", "b", "c"};
  t.AddRow({"acc", "0.5", "n/a", "0.9"});
  t.BoldBestPerRow(1, /*smaller_is_better=*/false);
  EXPECT_FALSE(t.bold[0][1]);
  EXPECT_FALSE(t.bold[0][2]);
  EXPECT_TRUE(t.bold[0][3]);
}

TEST(Table, TiesAsPrintedAreAllBold) {
  Table t;
  t.header = {"", "hand", "gaze", "combined"};
  t.AddRow({"Error", "0.500", "0.500", "0.700"});
  t.AddRow({"Grasp error", "1.000", "1.000", "1.000"});
  t.BoldBestPerRow(1);
  EXPECT_TRUE(t.bold[0][1]);
  EXPECT_TRUE(t.bold[0][2]);
  EXPECT_FALSE(t.bold[0][3]);
  EXPECT_TRUE(t.bold[1][1] && t.bold[1][2] && t.bold[1][3]);
  Table c;
  c.header = {"Method", "Mean"};
  c.AddRow({"a", "2.0"});
  c.AddRow({"b", "1.5"});
  c.AddRow({"c", "1.5"});
  c.BoldBestPerColumn(1);
  EXPECT_FALSE(c.bold[0][1]);
  EXPECT_TRUE(c.bold[1][1]);
  EXPECT_TRUE(c.bold[2][1]);
}

TEST(Table, CsvQuotesAndLatexEscapes) {
  Table t = Sample();
  t.AddRow({"NN, k=1", "1", "\"q\""});
  t.BoldBestPerColumn(1);
  EXPECT_EQ(t.ToCsv(), "Method,Mean,SEM\nLinear,2.6419,0.0240\nQuadratic_2,2.3664,0.0429\n\"NN, k=1\",1,\"\"\"q\"\"\"\n");
  const std::string tex = t.ToLatex();
  EXPECT_NE(tex.find("Quadratic\\_2 & 2.3664"), std::string::npos) << tex;
  EXPECT_NE(tex.find("\\textbf{1}"), std::string::npos) << tex;
  EXPECT_NE(tex.find("\\toprule"), std::string::npos);
  EXPECT_NE(tex.find("\\label{tab:x}"), std::string::npos);
}

TEST(Table, WritesThreeFiles) {
  testing::TempDir tmp;
  const auto paths = WriteTable(Sample(), tmp.path(), "table_4_1a");
  ASSERT_EQ(paths.size(), 3u);
  for (const auto& p : paths) EXPECT_GT(std::filesystem::file_size(p), 10u) << p;
  EXPECT_EQ(FormatNumber(1.23456, 2), "1.23");
  EXPECT_EQ(FormatNumber(std::nan(""), 2), "n/a");
}

}  // namespace HANDPOSE_TEST_FILE_ID
}  // namespace
}  // namespace handpose::report
