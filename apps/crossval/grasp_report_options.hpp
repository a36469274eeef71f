// Shared by `grasp` and `merge`: the report options every fold folder records (fold.json
// info.report), so that a merge reproduces the single run's report.
#pragma once

#include <nlohmann/json.hpp>

#include "handpose/eval/grasp_report.hpp"

namespace handpose::crossval {

inline nlohmann::json ReportOptionsToJson(const eval::GraspReportOptions& o) {
  return {{"title", o.title}, {"thesis_table", o.thesis_table}, {"group_kind", o.group_kind}, {"steps", o.steps},
          {"before_touch_s", o.before_touch_s}, {"thresholds", o.thresholds}, {"area_class", o.area_class},
          {"area_to_touch", o.area_to_touch}, {"figures", o.figures}};
}

inline eval::GraspReportOptions ReportOptionsFromJson(const nlohmann::json& j) {
  eval::GraspReportOptions o;
  o.title = j.value("title", o.title);
  o.thesis_table = j.value("thesis_table", o.thesis_table);
  o.group_kind = j.value("group_kind", o.group_kind);
  o.steps = j.value("steps", o.steps);
  o.before_touch_s = j.value("before_touch_s", o.before_touch_s);
  o.thresholds = j.value("thresholds", o.thresholds);
  o.area_class = j.value("area_class", o.area_class);
  o.area_to_touch = j.value("area_to_touch", o.area_to_touch);
  o.figures = j.value("figures", o.figures);
  return o;
}

}  // namespace handpose::crossval
