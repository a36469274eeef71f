// Trial segmentation (trials.hpp) and the descriptor's [[trials]] table.
#include <gtest/gtest.h>

#include "handpose/core/error.hpp"
#include "handpose/sync/descriptor.hpp"
#include "handpose/sync/trials.hpp"
#include "testing/testing.hpp"

namespace handpose::sync {
namespace {
namespace HANDPOSE_TEST_FILE_ID {

TEST(Trials, PausesWithoutContactSplitAtTheirMiddle) {
  // 60 Hz rows: touching 0-1 s, a 0.3 s dropout-like pause, touching to 2 s, a 1 s pause, touching 3-4 s.
  std::vector<double> t;
  std::vector<int> c;
  for (int k = 0; k <= 240; ++k) {
    const double x = k / 60.0;
    t.push_back(x);
    const bool on = (x <= 1.0) || (x >= 1.3 && x <= 2.0) || (x >= 3.0);
    c.push_back(on ? 2 : 0);
  }
  const TrialSegmentation s = SegmentTrialsByGaps(t, c, 0.5);
  ASSERT_EQ(s.names.size(), 2u);  // the 0.3 s pause does not split
  EXPECT_EQ(s.source, "contact_gaps");
  EXPECT_NEAR(s.end_s[0], 2.5, 1e-9);  // middle of the pause between 2.0 and 3.0
  for (std::size_t i = 0; i < t.size(); ++i) EXPECT_EQ(s.trial[i], t[i] < 2.5 ? 0 : 1) << t[i];
  EXPECT_EQ(s.rows[0] + s.rows[1], static_cast<int>(t.size()));
  EXPECT_EQ(SegmentTrialsByGaps(t, c, 0.2).names.size(), 3u);
  EXPECT_EQ(SegmentTrialsByGaps(t, std::vector<int>(t.size(), 0), 0.5).names.size(), 1u);
}

TEST(Trials, TableLookup) {
  const std::vector<TrialSpec> table = {{"a", 1.0, 2.0}, {"b", 2.0, 3.5}, {"c", 5.0, 6.0}};
  EXPECT_FALSE(TrialAt(table, 0.99));
  EXPECT_EQ(*TrialAt(table, 1.0), 0);
  EXPECT_EQ(*TrialAt(table, 2.0), 1);  // end exclusive, begin inclusive
  EXPECT_FALSE(TrialAt(table, 4.0));
  EXPECT_EQ(*TrialAt(table, 5.99), 2);
  EXPECT_FALSE(TrialAt(table, 6.0));
  const TrialSegmentation s = TrialsFromTable({1.5, 2.5, 5.5}, table);
  EXPECT_EQ(s.trial, (std::vector<int>{0, 1, 2}));
  EXPECT_EQ(s.names[1], "b");
  EXPECT_THROW(TrialsFromTable({4.0}, table), InputError);
}

TEST(Trials, DescriptorTableIsParsedAndChecked) {
  testing::TempDir dir;
  testing::WriteText(dir / "m.c3d", "x");
  testing::WriteText(dir / "t.csv", "x");
  const std::string head =
      "format = \"handpose.session-descriptor\"\nformat_version = 1\n[mocap]\nfile = \"m.c3d\"\n[touch]\nfile = "
      "\"t.csv\"\n[device]\nmodel = \"iPad 2\"\n";
  testing::WriteText(dir / "ok.toml", head + "[sync]\ntrial_gap_s = 0.8\n[[trials]]\nname = \"pinch\"\nbegin_s = 12.5\nend_s = 20\n"
                                              "[[trials]]\nbegin_s = 3\nend_s = 9.5\n");
  const SessionDescriptor d = ReadSessionDescriptor(dir / "ok.toml");
  ASSERT_EQ(d.trials.size(), 2u);
  EXPECT_EQ(d.trials[0].name, "trial2");  // sorted by begin; unnamed rows get their position
  EXPECT_EQ(d.trials[1].name, "pinch");
  EXPECT_DOUBLE_EQ(d.trials[1].end_s, 20.0);
  EXPECT_DOUBLE_EQ(d.sync.trial_gap_s, 0.8);
  auto fails = [&](const std::string& body, const std::string& what, bool top = false) {
    testing::WriteText(dir / "bad.toml", top ? body + head : head + body);
    try {
      ReadSessionDescriptor(dir / "bad.toml");
      ADD_FAILURE() << "accepted: " << body;
    } catch (const ConfigError& e) {
      EXPECT_NE(std::string(e.what()).find(what), std::string::npos) << e.what();
    }
  };
  fails("[[trials]]\nbegin_s = 1\nend_s = 5\n[[trials]]\nbegin_s = 4\nend_s = 6\n", "overlaps");
  fails("[[trials]]\nbegin_s = 5\nend_s = 5\n", "begin_s < end_s");
  fails("[[trials]]\nbegin_s = 5\n", "trials[0].begin_s/end_s");
  fails("[[trials]]\nbegin_s = 1\nend_s = 2\nstart = 3\n", "unknown key");
  fails("trials = 3\n", "array of tables", true);
  fails("[sync]\ntrial_gap_s = -1\n", "trial_gap_s");
}

}  // namespace HANDPOSE_TEST_FILE_ID
}  // namespace
}  // namespace handpose::sync
