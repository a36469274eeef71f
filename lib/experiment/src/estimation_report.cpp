#include "handpose/experiment/estimation_report.hpp"

#include <algorithm>
#include <bit>

#include <fmt/format.h>

#include "handpose/core/atomic_file.hpp"
#include "handpose/core/error.hpp"
#include "handpose/core/units.hpp"
#include "handpose/report/stats.hpp"

namespace handpose::experiment {

namespace fs = std::filesystem;
using estimation::EvaluationResult;
using estimation::kLabelsEstimated;
using estimation::kLabelsGiven;
using estimation::kLabelsStreaming;
using estimation::MethodResult;
using nlohmann::json;

const std::map<std::string, ThesisErrorRow>& ThesisTable41a() {
  static const std::map<std::string, ThesisErrorRow> t = {{"linear", {2.6419, 0.0240, 8.6017, 0.0336}},
                                                          {"quadratic", {2.3664, 0.0429, 8.3840, 0.0373}},
                                                          {"cubic", {4.0373, 0.0922, 12.3728, 0.0702}},
                                                          {"nn", {2.7463, 0.0236, 8.4193, 0.0382}},
                                                          {"pcb_ik", {2.9907, 0.0331, 7.1985, 0.0271}}};
  return t;
}
const std::map<std::string, ThesisErrorRow>& ThesisTable41b() {
  static const std::map<std::string, ThesisErrorRow> t = {{"linear", {3.9837, 0.0510, 9.0774, 0.0362}},
                                                          {"quadratic", {2.5520, 0.0479, 8.5656, 0.0368}},
                                                          {"cubic", {3.1652, 0.0415, 9.9411, 0.0424}},
                                                          {"nn", {4.5403, 0.0576, 10.1003, 0.0449}},
                                                          {"pcb_ik", {4.1488, 0.0440, 11.7594, 0.0455}}};
  return t;
}
const std::map<std::string, std::array<double, 4>>& ThesisTable42() {
  static const std::map<std::string, std::array<double, 4>> t = {{"linear", {52.66, 34.04, 64.35, 66.87}},
                                                                 {"quadratic", {55.66, 70.72, 79.36, 99.88}},
                                                                 {"cubic", {56.24, 52.38, 86.49, 99.33}},
                                                                 {"nn", {11.78, 21.34, 46.74, 99.55}},
                                                                 {"pcb_ik", {51.85, 51.50, 48.15, 62.88}}};
  return t;
}
const std::map<std::string, double>& ThesisTable43() {
  static const std::map<std::string, double> t = {
      {"linear", 0.0021}, {"quadratic", 0.0021}, {"cubic", 0.0519}, {"nn", 0.0446}, {"pcb_ik", 66.1898}};
  return t;
}

std::string MethodDisplayName(const std::string& m) {
  static const std::map<std::string, std::string> names = {{"linear", "Linear"},     {"quadratic", "Quadratic"},
                                                           {"cubic", "Cubic"},       {"nn", "NN"},
                                                           {"pcb_ik", "PCB IK"},     {"ceres_ik", "Synergy IK (Ceres LM)"}};
  const auto it = names.find(m);
  return it == names.end() ? m : it->second;
}

namespace {

// A section of templates/estimation_report.md ("%% name" up to the next section).
const std::string& ReportText(const std::string& name) {
  static const std::map<std::string, std::string> sections = [] {
    const std::string text =
#include "estimation_report_template.inc"
        ;
    std::map<std::string, std::string> out;
    std::string current;
    std::size_t pos = 0;
    while (pos < text.size()) {
      const std::size_t end = std::min(text.find('\n', pos), text.size());
      const std::string line = text.substr(pos, end - pos);
      if (line.rfind("%% ", 0) == 0) {
        current = line.substr(3);
        out[current];
      } else if (!current.empty()) {
        out[current] += line + (end < text.size() ? "\n" : "");
      }
      pos = end + 1;
    }
    return out;
  }();
  const auto it = sections.find(name);
  if (it == sections.end()) throw Error("estimation report template: no section '" + name + "'");
  return it->second;
}

json Stats(const std::vector<double>& x) {
  if (x.empty()) return {{"count", 0}, {"mean", nullptr}, {"sem", nullptr}, {"median", nullptr}};
  return {{"count", x.size()},
          {"mean", report::Mean(x)},
          {"sem", x.size() > 1 ? report::StandardErrorOfMean(x) : 0.0},
          {"median", report::Median(x)}};
}

std::string Num(double v, int decimals) { return report::FormatNumber(v, decimals); }

// "T+I+M" for a down mask (bit f = finger f).
std::string CombinationName(int mask) {
  static constexpr const char* kLetters[] = {"T", "I", "M", "R", "L"};
  std::string out;
  for (int f = 0; f < estimation::kFingers; ++f)
    if ((mask >> f) & 1) out += (out.empty() ? "" : "+") + std::string(kLetters[f]);
  return out.empty() ? "none" : out;
}

int FramesWith(const EvaluationResult& r, int k) {
  return static_cast<int>(std::count(r.num_contacts.begin(), r.num_contacts.end(), k));
}

// Accuracy (fraction) of frames with k contacts; nullopt when there are none.
std::optional<double> Accuracy(const EvaluationResult& r, const MethodResult& m, const char* mode, int k) {
  const auto& correct = m.modes.at(mode).label_correct;
  int n = 0, ok = 0;
  for (std::size_t i = 0; i < correct.size(); ++i)
    if (k == 0 || r.num_contacts[i] == k) {
      ++n;
      ok += correct[i];
    }
  if (n == 0) return std::nullopt;
  return static_cast<double>(ok) / n;
}

std::optional<double> MeanOf(const MethodResult* m, const char* mode, bool angle) {
  if (m == nullptr) return std::nullopt;
  const auto& v = angle ? m->modes.at(mode).joint_angle_deg : m->modes.at(mode).wrist_cm;
  if (v.empty()) return std::nullopt;
  return report::Mean(v);
}

// The longest run of consecutive evaluated frames within one trial (at most `cap`).
std::pair<std::size_t, std::size_t> FigureSection(const EvaluationResult& r, std::size_t cap) {
  std::size_t best_start = 0, best_len = 0, start = 0;
  for (std::size_t i = 0; i <= r.frames.size(); ++i) {
    const bool breaks = i == r.frames.size() || (i > start && (r.trial[i] != r.trial[i - 1] || r.frames[i] != r.frames[i - 1] + 1));
    if (breaks) {
      if (i - start > best_len) {
        best_len = i - start;
        best_start = start;
      }
      start = i;
    }
  }
  return {best_start, std::min(best_len, cap)};
}
std::string QuadraticVsLinear(const EvaluationResult& r) {
  const MethodResult* quad = r.Find("quadratic");
  const MethodResult* lin = r.Find("linear");
  if (quad == nullptr || lin == nullptr || !r.holdout.contains("quadratic") || !r.holdout.contains("linear")) return "";
  const auto qa = MeanOf(quad, kLabelsGiven, true), la = MeanOf(lin, kLabelsGiven, true);
  const auto qd = MeanOf(quad, kLabelsGiven, false), ld = MeanOf(lin, kLabelsGiven, false);
  if (!qa || !la || !qd || !ld) return "";
  const auto& hq = r.holdout.at("quadratic");
  const auto& hl = r.holdout.at("linear");
  std::string md = "\n### Quadratic vs linear encoding\n\n";
  md += fmt::format("Labels given, test session: quadratic {:.3f} cm / {:.3f} deg, linear {:.3f} cm / {:.3f} deg. "
                    "Refitted on a random {} training frames and scored on {} held-out training frames (same trials, same "
                    "hand shapes): quadratic {:.3f} cm / {:.3f} deg, linear {:.3f} cm / {:.3f} deg.\n\n",
                    *qd, *qa, *ld, *la, hq.train_frames, hq.holdout_frames, hq.wrist_cm, hq.joint_angle_deg, hl.wrist_cm,
                    hl.joint_angle_deg);
  const bool quad_better_inside = hq.joint_angle_deg < hl.joint_angle_deg && hq.wrist_cm < hl.wrist_cm;
  const bool quad_worse_outside = *qa > *la || *qd > *ld;
  if (quad_better_inside && quad_worse_outside) {
    md += ReportText("quadratic_gap");
  } else if (!quad_worse_outside) {
    md += ReportText("quadratic_not_worse");
  } else {
    md += ReportText("quadratic_fitting_problem");
  }
  return md;
}

// Both share the section of consecutive frames: Fig. 4.6 (wrist yaw) and the smoothness figure.
std::pair<std::optional<report::LineFigure>, std::optional<report::LineFigure>> YawAndChangeFigures(
    const EvaluationResult& r, const estimation::PoseLayout& layout) {

  const auto [start, len] = FigureSection(r, 150);
  if (len < 2) return {};
  {
    report::LineFigure yaw;
    yaw.title = "Figure 4.6: wrist yaw (rotation about the tablet normal), labels estimated every frame";
    yaw.x_label = "time (s)";
    yaw.y_label = "wrist yaw (deg)";
    report::LineFigure change;
    change.title = "Smoothness: mean |frame-to-frame change| of the joint angles, labels estimated";
    change.x_label = "time (s)";
    change.y_label = "deg per frame";
    report::Series gt{"ground truth", {}, {}, {}, "lines", 3};
    report::Series gt_change{"ground truth", {}, {}, {}, "lines", 3};
    std::vector<double> gt_yaw(len);
    const double t0 = r.time_s[start];
    for (std::size_t i = 0; i < len; ++i) {
      double y = r.truth(static_cast<Eigen::Index>(start + i), layout.root_yaw);
      if (i > 0) y = estimation::UnwrapAround(y, gt_yaw[i - 1]);
      gt_yaw[i] = y;
      gt.x.push_back(r.time_s[start + i] - t0);
      gt.y.push_back(kDegPerRad * y);
      if (i > 0) {
        const auto a = static_cast<Eigen::Index>(start + i);
        gt_change.x.push_back(r.time_s[start + i] - t0);
        gt_change.y.push_back(kDegPerRad * estimation::MeanJointAngleErrorRad(layout, r.truth.row(a).transpose(),
                                                                              r.truth.row(a - 1).transpose()));
      }
    }
    yaw.series.push_back(gt);
    change.series.push_back(gt_change);
    for (const auto& m : r.methods) {
      const Eigen::MatrixXd& poses = m.modes.at(kLabelsEstimated).poses;
      report::Series s{MethodDisplayName(m.name), {}, {}, {}, "lines", 1};
      report::Series d{MethodDisplayName(m.name), {}, {}, {}, "lines", 1};
      for (std::size_t i = 0; i < len; ++i) {
        const auto a = static_cast<Eigen::Index>(start + i);
        s.x.push_back(r.time_s[start + i] - t0);
        s.y.push_back(kDegPerRad * estimation::UnwrapAround(poses(a, layout.root_yaw), gt_yaw[i]));
        if (i > 0) {
          d.x.push_back(r.time_s[start + i] - t0);
          d.y.push_back(kDegPerRad * estimation::MeanJointAngleErrorRad(layout, poses.row(a).transpose(), poses.row(a - 1).transpose()));
        }
      }
      yaw.series.push_back(s);
      change.series.push_back(d);
    }
    return {yaw, change};
  }
}

}  // namespace

report::Table EstimationErrorTable(const EvaluationResult& r, const char* mode, const std::map<std::string, ThesisErrorRow>* thesis,
                         const std::string& caption, const std::string& label) {
  report::Table t;
  t.caption = caption;
  t.label = label;
  t.header = {"Method", "Distance mean (cm)", "Distance SEM", "Angle mean (deg)", "Angle SEM"};
  if (thesis) t.header.insert(t.header.end(), {"Thesis distance (cm)", "Thesis angle (deg)"});
  for (const auto& m : r.methods) {
    const auto& mr = m.modes.at(mode);
    std::vector<std::string> row = {MethodDisplayName(m.name)};
    for (const auto* v : {&mr.wrist_cm, &mr.joint_angle_deg}) {
      row.push_back(v->empty() ? "n/a" : Num(report::Mean(*v), 4));
      row.push_back(v->size() > 1 ? Num(report::StandardErrorOfMean(*v), 4) : "n/a");
    }
    if (thesis) {
      const auto it = thesis->find(m.name);
      row.push_back(it == thesis->end() ? "—" : Num(it->second.dist_mean, 4) + " ± " + Num(it->second.dist_sem, 4));
      row.push_back(it == thesis->end() ? "—" : Num(it->second.angle_mean, 4) + " ± " + Num(it->second.angle_sem, 4));
    }
    t.AddRow(row);
  }
  t.BoldBestPerColumn(1);
  t.BoldBestPerColumn(3);
  return t;
}


report::Table LabellingAccuracyTable(const EvaluationResult& r) {
  report::Table t;
  t.caption = "Table 4.2: finger labelling accuracy (%) per number of fingers in contact, labels estimated every frame";
  t.label = "tab:estimation-4.2";
  t.header = {"Method"};
  for (int k : {2, 3, 4, 5}) t.header.push_back(fmt::format("{} fingers (n = {})", k, FramesWith(r, k)));
  t.header.push_back(fmt::format("All (n = {})", r.frames.size()));
  t.header.insert(t.header.end(), {"Thesis 2", "Thesis 3", "Thesis 4", "Thesis 5"});
  for (const auto& m : r.methods) {
    std::vector<std::string> row = {MethodDisplayName(m.name)};
    for (int k : {2, 3, 4, 5, 0}) {
      const auto a = Accuracy(r, m, kLabelsEstimated, k);
      row.push_back(a ? Num(100 * *a, 2) : "no test frames");
    }
    const auto it = ThesisTable42().find(m.name);
    for (int k = 0; k < 4; ++k) row.push_back(it == ThesisTable42().end() ? "—" : Num(it->second[k], 2));
    t.AddRow(row);
  }
  for (int col = 1; col <= 5; ++col) t.BoldBestPerColumn(col, false);
return t;
}

report::Table TimingTable(const EvaluationResult& r, int pcb_iterations) {
  report::Table t;
  t.caption = "Table 4.3: computation time per pose (median over repeated runs in one process; labels given), and per frame "
              "with generate-and-test labelling";
  t.label = "tab:estimation-4.3";
  t.header = {"Method", "Per pose (ms)", "Per frame with labelling (ms)", "Thesis per pose (ms)"};
  for (const auto& m : r.methods) {
    const auto it = ThesisTable43().find(m.name);
    t.AddRow({MethodDisplayName(m.name) + (m.name == "pcb_ik" ? fmt::format(" ({} iterations)", pcb_iterations) : ""),
              Num(m.time_per_pose_ms, 5), Num(m.time_per_frame_labelling_ms, 5),
              it == ThesisTable43().end() ? "—" : Num(it->second, 4)});
  }
  t.BoldBestPerColumn(1);
  t.BoldBestPerColumn(2);
return t;
}

SmoothnessByMethod MeasureSmoothnessByMethod(const EvaluationResult& r, const estimation::PoseLayout& layout) {
  SmoothnessByMethod smooth;
  for (const auto& m : r.methods)
    for (const char* mode : {kLabelsGiven, kLabelsEstimated, kLabelsStreaming})
      smooth[m.name][mode] = estimation::MeasureSmoothness(layout, m.modes.at(mode).poses, r.frames, r.trial);
  return smooth;
}

report::Table SmoothnessTable(const EvaluationResult& r, const estimation::PoseLayout& layout, const SmoothnessByMethod& smooth) {

  report::Table t;
  t.caption = "Smoothness: mean absolute frame-to-frame change of the output (consecutive frames of one trial)";
  t.label = "tab:estimation-smoothness";
  t.header = {"Method", "Angles, labels estimated (deg)", "Wrist, labels estimated (cm)", "Angles, streaming (deg)",
              "Wrist, streaming (cm)", "Angles, labels given (deg)"};
  const auto gt = estimation::MeasureSmoothness(layout, r.truth, r.frames, r.trial);
  t.AddRow({"Ground truth", Num(gt.joint_angle_deg, 4), Num(gt.wrist_cm, 4), Num(gt.joint_angle_deg, 4),
            Num(gt.wrist_cm, 4), Num(gt.joint_angle_deg, 4)});
  for (const auto& m : r.methods) {
    const auto& s = smooth.at(m.name);
    t.AddRow({MethodDisplayName(m.name), Num(s.at(kLabelsEstimated).joint_angle_deg, 4), Num(s.at(kLabelsEstimated).wrist_cm, 4),
              Num(s.at(kLabelsStreaming).joint_angle_deg, 4), Num(s.at(kLabelsStreaming).wrist_cm, 4),
              Num(s.at(kLabelsGiven).joint_angle_deg, 4)});
  }
return t;
}

report::Table CombinationTable(const EvaluationResult& r) {
  report::Table t;
  t.caption = "Errors per finger combination, labels given: wrist distance (cm) / mean joint-angle error (deg)";
  t.label = "tab:estimation-combinations";
  t.header = {"Combination", "Training frames", "Test frames"};
  for (const auto& m : r.methods) t.header.push_back(MethodDisplayName(m.name));
  std::map<int, std::vector<std::size_t>> rows_of;
  for (std::size_t i = 0; i < r.down_mask.size(); ++i) rows_of[r.down_mask[i]].push_back(i);
  for (const auto& [mask, rows] : rows_of) {
    const auto it = r.train_combination_frames.find(mask);
    std::vector<std::string> row = {CombinationName(mask), std::to_string(it == r.train_combination_frames.end() ? 0 : it->second),
                                    std::to_string(rows.size())};
    for (const auto& m : r.methods) {
      const auto& mr = m.modes.at(kLabelsGiven);
      double d = 0, a = 0;
      for (std::size_t i : rows) {
        d += mr.wrist_cm[i];
        a += mr.joint_angle_deg[i];
      }
      row.push_back(Num(d / static_cast<double>(rows.size()), 2) + " / " + Num(a / static_cast<double>(rows.size()), 2));
    }
    t.AddRow(row);
  }
return t;
}

std::optional<report::LineFigure> WristYawFigure(const EvaluationResult& r, const estimation::PoseLayout& layout) {
  return YawAndChangeFigures(r, layout).first;
}

std::optional<report::LineFigure> SmoothnessFigure(const EvaluationResult& r, const estimation::PoseLayout& layout) {
  return YawAndChangeFigures(r, layout).second;
}

std::optional<report::LineFigure> PcbTraceFigure(const EvaluationResult& r, int pcb_iterations, bool angle) {
  if (r.trace_iterations.empty()) return std::nullopt;
  std::vector<double> it(r.trace_iterations.begin(), r.trace_iterations.end());
  report::LineFigure a;
  a.title = "Figure 4.3 (top): PCB IK wrist position error vs iterations (labels given)";
  a.x_label = "iterations";
  a.y_label = "wrist distance (cm)";
  a.series.push_back({"PCB IK", it, r.trace_wrist_cm, {}, "lines", 2});
  a.vertical_lines = {static_cast<double>(pcb_iterations)};
  if (!angle) return a;
  report::LineFigure b = a;
  b.title = "Figure 4.3 (bottom): PCB IK mean joint-angle error vs iterations (labels given)";
  b.y_label = "joint-angle error (deg)";
  b.series[0].y = r.trace_joint_angle_deg;
  return b;
}


std::vector<Finding> CheckFindings(const EvaluationResult& r) {
  std::vector<Finding> out;
  const MethodResult* quad = r.Find("quadratic");
  const MethodResult* pcb = r.Find("pcb_ik");
  const MethodResult* cubic = r.Find("cubic");
  auto best_of = [&](const char* mode, bool angle) {
    std::string name;
    double best = 1e300;
    for (const auto& m : r.methods) {
      const auto v = MeanOf(&m, mode, angle);
      if (v && *v < best) {
        best = *v;
        name = m.name;
      }
    }
    return std::pair{name, best};
  };
  {
    Finding f{"Quadratic encoding has the lowest wrist and joint-angle errors when labels are estimated (Table 4.1b)", {}, ""};
    if (quad) {
      const auto [bd, vd] = best_of(kLabelsEstimated, false);
      const auto [ba, va] = best_of(kLabelsEstimated, true);
      f.reproduced = bd == "quadratic" && ba == "quadratic";
      f.detail = fmt::format("lowest distance: {} ({:.3f} cm; quadratic {:.3f} cm); lowest angle error: {} ({:.3f} deg; quadratic {:.3f} deg)",
                             MethodDisplayName(bd), vd, *MeanOf(quad, kLabelsEstimated, false), MethodDisplayName(ba), va,
                             *MeanOf(quad, kLabelsEstimated, true));
    }
    out.push_back(f);
  }
  {
    Finding f{"PCB IK has the lowest joint-angle error when the true labels are given (Table 4.1a)", {}, ""};
    if (pcb) {
      const auto [ba, va] = best_of(kLabelsGiven, true);
      f.reproduced = ba == "pcb_ik";
      f.detail = fmt::format("lowest angle error: {} ({:.3f} deg); PCB IK {:.3f} deg", MethodDisplayName(ba), va,
                             *MeanOf(pcb, kLabelsGiven, true));
    }
    out.push_back(f);
  }
  {
    Finding f{"Cubic encoding overfits: lower training error than quadratic but higher test error (labels given)", {}, ""};
    if (cubic && quad && r.fit_summaries.contains("cubic") && r.fit_summaries.contains("quadratic")) {
      const double train_c = r.fit_summaries.at("cubic").train_rmse.mean();
      const double train_q = r.fit_summaries.at("quadratic").train_rmse.mean();
      const double test_c = *MeanOf(cubic, kLabelsGiven, true), test_q = *MeanOf(quad, kLabelsGiven, true);
      const double dist_c = *MeanOf(cubic, kLabelsGiven, false), dist_q = *MeanOf(quad, kLabelsGiven, false);
      f.reproduced = train_c < train_q && test_c > test_q && dist_c > dist_q;
      f.detail = fmt::format("training RMSE (mean over DOFs, rad/cm) cubic {:.4g} vs quadratic {:.4g}; test angle error "
                             "cubic {:.3f} vs quadratic {:.3f} deg; test distance cubic {:.3f} vs quadratic {:.3f} cm",
                             train_c, train_q, test_c, test_q, dist_c, dist_q);
    }
    out.push_back(f);
  }
  {
    Finding f{"Five-finger labelling by quadratic encoding is about 99 % correct (Table 4.2; reproduced if >= 98 %)", {}, ""};
    if (quad) {
      const auto acc = Accuracy(r, *quad, kLabelsEstimated, 5);
      if (acc) {
        f.reproduced = *acc >= 0.98;
        f.detail = fmt::format("quadratic five-finger accuracy {:.2f} % over {} test frames (thesis 99.88 %)", 100 * *acc,
                               FramesWith(r, 5));
      } else {
        f.detail = "no five-finger frame in the test set";
      }
    }
    out.push_back(f);
  }
  {
    Finding f{"Quadratic encoding is far faster than PCB IK (Table 4.3; reproduced if >= 100x faster per pose)", {}, ""};
    if (quad && pcb && quad->time_per_pose_ms > 0) {
      const double ratio = pcb->time_per_pose_ms / quad->time_per_pose_ms;
      f.reproduced = ratio >= 100;
      f.detail = fmt::format("quadratic {:.5f} ms, PCB IK {:.4f} ms per pose: {:.0f}x (thesis {:.0f}x)",
                             quad->time_per_pose_ms, pcb->time_per_pose_ms, ratio, 66.1898 / 0.0021);
      f.timing_detail = true;
    }
    out.push_back(f);
  }
  return out;
}

// Why the quadratic encoding can lose to the linear one, with this run's numbers: a fit
// that is better within the training distribution (random held-out training frames) but

// results.json: method -> label mode -> metric -> statistic.
json EstimationResults(const EvaluationResult& r, const estimation::PoseLayout& layout, const EstimationReportInfo& info) {
  const SmoothnessByMethod smooth = MeasureSmoothnessByMethod(r, layout);
  const auto findings = CheckFindings(r);
  json results;
  results["provenance"] = info.provenance;
  results["experiment"] = info.experiment;
  for (const auto& m : r.methods) {
    json& jm = results[m.name];
    for (const char* mode : {kLabelsGiven, kLabelsEstimated, kLabelsStreaming}) {
      const auto& mr = m.modes.at(mode);
      json& j = jm[mode];
      j["wrist_distance_cm"] = Stats(mr.wrist_cm);
      j["joint_angle_deg"] = Stats(mr.joint_angle_deg);
      j["frame_to_frame_joint_angle_deg"] = {{"mean", smooth.at(m.name).at(mode).joint_angle_deg}};
      j["frame_to_frame_wrist_cm"] = {{"mean", smooth.at(m.name).at(mode).wrist_cm}};
      if (std::string(mode) != kLabelsGiven) {
        json acc;
        for (int k : {2, 3, 4, 5, 0}) {
          const auto a = Accuracy(r, m, mode, k);
          acc[k == 0 ? "all_fingers" : fmt::format("{}_fingers", k)] = a ? json(*a) : json(nullptr);
        }
        j["labelling_accuracy"] = acc;
      }
    }
    jm[kLabelsGiven]["time_per_pose_ms"] = {{"median", m.time_per_pose_ms}};
    jm[kLabelsEstimated]["time_per_frame_ms"] = {{"median", m.time_per_frame_labelling_ms}};
    jm[kLabelsStreaming]["relabels"] = {{"count", m.relabels_streaming}};
    if (r.fit_summaries.contains(m.name)) {
      const auto& s = r.fit_summaries.at(m.name);
      // Per-DOF training RMSEs come in rad (angles) and cm (root translation): one mean per unit.
      double sum_rad = 0, sum_cm = 0;
      int n_rad = 0, n_cm = 0;
      for (Eigen::Index d = 0; d < s.train_rmse.size(); ++d) {
        const bool angular = static_cast<std::size_t>(d) < layout.angular.size() && layout.angular[static_cast<std::size_t>(d)];
        (angular ? sum_rad : sum_cm) += s.train_rmse[d];
        ++(angular ? n_rad : n_cm);
      }
      jm["fit"] = {{"num_samples", s.num_samples}, {"num_features", s.num_features}, {"numerical_rank", s.numerical_rank},
                   {"condition_number", s.condition_number},
                   {"train_rmse_mean_rad", n_rad > 0 ? json(sum_rad / n_rad) : json(nullptr)},
                   {"train_rmse_mean_cm", n_cm > 0 ? json(sum_cm / n_cm) : json(nullptr)}};
    }
    if (r.holdout.contains(m.name)) {
      const auto& h = r.holdout.at(m.name);
      jm["training_holdout"] = {{"fit_frames", h.train_frames}, {"holdout_frames", h.holdout_frames},
                                {"wrist_distance_cm", {{"mean", h.wrist_cm}}}, {"joint_angle_deg", {{"mean", h.joint_angle_deg}}}};
    }
  }
  json thesis;
  for (const auto& [m, row] : ThesisTable41a())
    thesis[m][kLabelsGiven] = {{"wrist_distance_cm", {{"mean", row.dist_mean}, {"sem", row.dist_sem}}},
                               {"joint_angle_deg", {{"mean", row.angle_mean}, {"sem", row.angle_sem}}},
                               {"time_per_pose_ms", {{"median", ThesisTable43().at(m)}}}};
  for (const auto& [m, row] : ThesisTable41b()) {
    thesis[m][kLabelsEstimated] = {{"wrist_distance_cm", {{"mean", row.dist_mean}, {"sem", row.dist_sem}}},
                                   {"joint_angle_deg", {{"mean", row.angle_mean}, {"sem", row.angle_sem}}}};
    const auto& acc = ThesisTable42().at(m);
    thesis[m][kLabelsEstimated]["labelling_accuracy"] = {
        {"2_fingers", acc[0] / 100}, {"3_fingers", acc[1] / 100}, {"4_fingers", acc[2] / 100}, {"5_fingers", acc[3] / 100}};
  }
  results["thesis"] = thesis;
  for (const auto& f : findings)
    results["findings"].push_back({{"finding", f.claim},
                                   {"reproduced", f.reproduced ? json(*f.reproduced) : json(nullptr)},
                                   {"detail", f.detail},
                                   {"timing_detail", f.timing_detail}});
  return results;
}

EstimationReportFiles WriteEstimationReport(const EvaluationResult& r, const estimation::PoseLayout& layout,
                                            const EstimationReportInfo& info, const fs::path& dir) {
  fs::create_directories(dir);
  EstimationReportFiles files;
  const SmoothnessByMethod smooth = MeasureSmoothnessByMethod(r, layout);
  std::vector<std::pair<std::string, report::Table>> tables;
  tables.emplace_back("table_4_1a", EstimationErrorTable(r, kLabelsGiven, &ThesisTable41a(),
                                                         "Table 4.1a: wrist position error and mean joint-angle error, ground-truth finger labels given",
                                                         "tab:estimation-4.1a"));
  tables.emplace_back("table_4_1b", EstimationErrorTable(r, kLabelsEstimated, &ThesisTable41b(),
                                                         "Table 4.1b: errors with finger labels estimated every frame (generate and test)",
                                                         "tab:estimation-4.1b"));
  tables.emplace_back("table_4_1c", EstimationErrorTable(r, kLabelsStreaming, nullptr,
                                                         "Table 4.1c (not in the thesis): errors with streaming labels, recomputed only when a new contact id appears",
                                                         "tab:estimation-4.1c"));
  tables.emplace_back("table_4_2", LabellingAccuracyTable(r));
  tables.emplace_back("table_4_3", TimingTable(r, info.pcb_iterations));
  tables.emplace_back("table_smoothness", SmoothnessTable(r, layout, smooth));
  tables.emplace_back("table_combinations", CombinationTable(r));
  for (const auto& [stem, table] : tables)
    for (const auto& p : report::WriteTable(table, dir, stem)) files.tables.push_back(p);

  std::vector<std::string> figures;
  const auto figure = [&](const std::optional<report::LineFigure>& f, const std::string& stem) {
    if (!f) return;
    for (const auto& p : report::WriteFigure(*f, dir, stem)) {
      figures.push_back(p.string());
      files.figures.push_back(p);
    }
  };
  const auto [yaw, change] = YawAndChangeFigures(r, layout);
  figure(yaw, "fig-4-6-wrist-yaw");
  figure(change, "fig-smoothness");
  figure(PcbTraceFigure(r, info.pcb_iterations, false), "fig-4-3-pcb-wrist");
  figure(PcbTraceFigure(r, info.pcb_iterations, true), "fig-4-3-pcb-angle");

  const auto findings = CheckFindings(r);
  files.results = EstimationResults(r, layout, info);
  WriteFileAtomic(dir / "results.json", files.results.dump(2) + "\n");

  std::string md = info.title_note.empty() ? "" : info.title_note + "\n\n";
  md += "# Hand pose estimation from fingertip positions (thesis chapter 4)\n\n";
  md += fmt::format("Generated by `{}` ({}, commit {}).\n\n", info.provenance.value("tool", ""), info.provenance.value("tool_version", ""),
                    info.provenance.value("git_commit", ""));
  md += "## Data\n\n";
  md += fmt::format("- training: `{}` ({} frames{})\n", info.train, r.num_train_frames,
                    info.experiment.contains("train_written_by") ? ", written by " + info.experiment["train_written_by"].get<std::string>() : "");
  if (info.loto) md += fmt::format("- leave-one-trial-out within the training session: {} folds\n", r.num_folds);
  else md += fmt::format("- test: `{}`{}\n", info.test,
                         info.experiment.contains("test_written_by") ? " (written by " + info.experiment["test_written_by"].get<std::string>() + ")" : "");
  md += fmt::format("- evaluated frames: {} (left out: {} with fewer than 2 contacts, {} with a finger combination not "
                    "recorded in training — the thesis removed the same kinds of frames)\n",
                    r.frames.size(), r.skipped_too_few_contacts, r.skipped_unseen_combination);
  {
    int train_contact_frames = 0;
    for (const auto& [mask, count] : r.train_combination_frames) train_contact_frames += count;
    std::string recorded, transient;
    for (const auto& [mask, count] : r.train_combination_frames) {
      if (std::popcount(static_cast<unsigned>(mask)) < 2) continue;
      const bool kept = count >= info.min_combination_share * train_contact_frames;
      (kept ? recorded : transient) += fmt::format(" {} ({});", CombinationName(mask), count);
    }
    md += fmt::format("- training combinations (>= 2 fingers) counted as recorded (at least {:.1f} % of the {} training frames "
                      "with contact; frames in parentheses):{}\n",
                      100 * info.min_combination_share, train_contact_frames, recorded.empty() ? " none" : recorded);
    if (!transient.empty())
      md += "- combinations seen in training only in passing (staggered landings and lift-offs), so their test frames are "
            "left out:" + transient + "\n";
    if (!r.skipped_combination_frames.empty()) {
      md += "- test frames left out per combination:";
      for (const auto& [mask, count] : r.skipped_combination_frames) md += fmt::format(" {} {};", CombinationName(mask), count);
      md += "\n";
    }
  }
  md += "- evaluated frames per number of contacts:";
  for (int k = 2; k <= 5; ++k) md += fmt::format(" {}: {};", k, FramesWith(r, k));
  md += "\n";
  for (int k = 2; k <= 5; ++k)
    if (FramesWith(r, k) == 0)
      md += fmt::format("- **no evaluated test frame has {} contacts**: the {}-finger column of Table 4.2 reads \"no test "
                        "frames\" and nothing is concluded about {}-finger labelling from this run.\n", k, k, k);
  if (!r.explained_variance.empty()) {
    md += "- PCB IK synergies, variance explained by 3k-3 components (thesis: 68 / 87 / 94 / 97 %):";
    for (const auto& [k, v] : r.explained_variance) md += fmt::format(" {} contacts {:.1f} %;", k, 100 * v);
    md += "\n";
  }
  md += ReportText("sem_note");
  md += ReportText("thesis_data_note");
  md += "## Tables\n\n";
  for (const auto& [stem, table] : tables) md += table.ToMarkdown() + "\n" + fmt::format("(`{0}.md`, `{0}.csv`, `{0}.tex`)\n\n", stem);
  md += "## Figures\n\n";
  for (const auto& f : figures)
    if (fs::path(f).extension() == ".png") md += fmt::format("![{0}]({0})\n\n", fs::path(f).filename().string());
  md += "## Findings of the thesis, checked\n\n";
  for (const auto& f : findings) {
    const std::string verdict = !f.reproduced ? "NOT EVALUATED" : (*f.reproduced ? "REPRODUCED" : "NOT REPRODUCED");
    md += fmt::format("- **{}** — {}. {}\n", verdict, f.claim, f.detail.empty() ? "(method not run)" : f.detail + ".");
  }
  md += QuadraticVsLinear(r);
  md += ReportText("findings_note");
  md += fmt::format(fmt::runtime(ReportText("method_notes")), fmt::arg("lifted_value_in", Num(info.lifted_value_in, 2)),
                    fmt::arg("pcb_iterations", info.pcb_iterations));
  WriteFileAtomic(dir / "report.md", md);
  WriteFileAtomic(dir / "config.toml", info.config_toml);
  WriteFileAtomic(dir / "provenance.json", info.provenance.dump(2) + "\n");
  return files;
}

}  // namespace handpose::experiment
