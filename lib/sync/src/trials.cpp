#include "handpose/sync/trials.hpp"

#include <algorithm>

#include <fmt/format.h>

#include "handpose/core/error.hpp"

namespace handpose::sync {

TrialSegmentation SegmentTrialsByGaps(const std::vector<double>& time_s, const std::vector<int>& contacts,
                                      double gap_s) {
  TrialSegmentation s;
  s.source = "contact_gaps";
  const std::size_t n = time_s.size();
  s.trial.assign(n, 0);
  if (n == 0) return s;
  // Boundaries: the middle of every long enough pause between two touching rows.
  std::vector<double> cuts;
  double last_touch = -1.0;
  bool seen = false;
  for (std::size_t i = 0; i < n; ++i) {
    if (contacts[i] <= 0) continue;
    if (seen && time_s[i] - last_touch >= gap_s) cuts.push_back((time_s[i] + last_touch) / 2);
    last_touch = time_s[i];
    seen = true;
  }
  std::size_t k = 0;
  for (std::size_t i = 0; i < n; ++i) {
    while (k < cuts.size() && time_s[i] >= cuts[k]) ++k;
    s.trial[i] = static_cast<int>(k);
  }
  const std::size_t trials = cuts.size() + 1;
  s.rows.assign(trials, 0);
  for (int t : s.trial) ++s.rows[static_cast<std::size_t>(t)];
  for (std::size_t t = 0; t < trials; ++t) {
    s.names.push_back(fmt::format("trial{}", t + 1));
    s.begin_s.push_back(t == 0 ? time_s.front() : cuts[t - 1]);
    s.end_s.push_back(t + 1 == trials ? time_s.back() : cuts[t]);
  }
  return s;
}

std::optional<int> TrialAt(const std::vector<TrialSpec>& table, double t_s) {
  const auto it = std::upper_bound(table.begin(), table.end(), t_s,
                                   [](double t, const TrialSpec& spec) { return t < spec.begin_s; });
  if (it == table.begin()) return std::nullopt;
  const auto& spec = *(it - 1);
  if (t_s >= spec.end_s) return std::nullopt;
  return static_cast<int>(it - 1 - table.begin());
}

TrialSegmentation TrialsFromTable(const std::vector<double>& time_s, const std::vector<TrialSpec>& table) {
  TrialSegmentation s;
  s.source = "descriptor";
  s.rows.assign(table.size(), 0);
  for (const auto& spec : table) {
    s.names.push_back(spec.name);
    s.begin_s.push_back(spec.begin_s);
    s.end_s.push_back(spec.end_s);
  }
  for (std::size_t i = 0; i < time_s.size(); ++i) {
    const auto t = TrialAt(table, time_s[i]);
    if (!t)
      throw InputError::At("trial table", fmt::format("row {}", i), "a time inside a [[trials]] span",
                           fmt::format("{:.4f} s", time_s[i]));
    s.trial.push_back(*t);
    ++s.rows[static_cast<std::size_t>(*t)];
  }
  return s;
}

}  // namespace handpose::sync
