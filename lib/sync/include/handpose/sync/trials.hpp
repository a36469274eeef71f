// Trials of a synchronised session (docs/session-descriptor.md): from the descriptor's
// [[trials]] table (spans of the mocap clock), or by cutting the session at pauses
// without any touch contact. Times in s on the mocap clock.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "handpose/sync/descriptor.hpp"

namespace handpose::sync {

struct TrialSegmentation {
  std::vector<int> trial;  // per row, 0-based, non-decreasing
  std::vector<std::string> names;
  std::vector<double> begin_s, end_s;  // per trial (mocap clock)
  std::vector<int> rows;               // rows per trial
  std::string source;                  // "descriptor" | "contact_gaps"
};

// Rows (increasing time_s) with their number of touch contacts. A pause of at least
// `gap_s` between two rows with contacts starts a new trial; rows without contacts in a
// pause go to the trial whose side of the pause's middle they are on. Trials are named
// trial1, trial2, ... One trial when no pause qualifies (or nothing touches).
TrialSegmentation SegmentTrialsByGaps(const std::vector<double>& time_s, const std::vector<int>& contacts,
                                      double gap_s);

// Index into `table` (sorted, non-overlapping: ReadSessionDescriptor) of the trial
// holding t (begin inclusive, end exclusive), nullopt outside every trial.
std::optional<int> TrialAt(const std::vector<TrialSpec>& table, double t_s);

// Rows labelled by the table (every row must lie in a trial: drop the others first).
// Trial indices are the table's; trials without rows keep their index (rows = 0).
TrialSegmentation TrialsFromTable(const std::vector<double>& time_s, const std::vector<TrialSpec>& table);

}  // namespace handpose::sync
