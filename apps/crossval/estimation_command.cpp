#include "estimation_command.hpp"

#include <algorithm>
#include <bit>
#include <filesystem>
#include <optional>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "handpose/core/atomic_file.hpp"
#include "handpose/core/error.hpp"
#include "handpose/core/logging.hpp"
#include "handpose/core/units.hpp"
#include "handpose/estimation/evaluation.hpp"
#include "handpose/estimation/session_file.hpp"
#include "handpose/io/h5_file.hpp"
#include "handpose/kinematics/hand_model.hpp"
#include "handpose/report/figure.hpp"
#include "handpose/report/stats.hpp"
#include "handpose/report/table.hpp"

namespace handpose::crossval {
namespace {

namespace fs = std::filesystem;
using estimation::EvaluationResult;
using estimation::kLabelsEstimated;
using estimation::kLabelsGiven;
using estimation::kLabelsStreaming;
using estimation::MethodResult;
using nlohmann::json;

struct EstimationConfig {
  std::string train, test, report, hand_model = "configs/hand/default-48dof.toml";
  bool loto = false;
  std::vector<std::string> methods = {"linear", "quadratic", "cubic", "nn", "pcb_ik", "ceres_ik"};
  int pcb_iterations = 100;
  int timing_repeats = 21;
  int trace_iterations = 200;
  int trace_frames = 300;
  double lifted_value_in = -1.0;
  double ridge = 0.0;
  double translation_scale_per_cm = 0.01;
  double min_combination_share = 0.01;
  std::string nn_method = "kdtree";
};

// The thesis's numbers (Tables 4.1a/b, 4.2, 4.3), copied from the text.
struct ThesisRow {
  double dist_mean, dist_sem, angle_mean, angle_sem;
};
const std::map<std::string, ThesisRow> kThesis41a = {{"linear", {2.6419, 0.0240, 8.6017, 0.0336}},
                                                     {"quadratic", {2.3664, 0.0429, 8.3840, 0.0373}},
                                                     {"cubic", {4.0373, 0.0922, 12.3728, 0.0702}},
                                                     {"nn", {2.7463, 0.0236, 8.4193, 0.0382}},
                                                     {"pcb_ik", {2.9907, 0.0331, 7.1985, 0.0271}}};
const std::map<std::string, ThesisRow> kThesis41b = {{"linear", {3.9837, 0.0510, 9.0774, 0.0362}},
                                                     {"quadratic", {2.5520, 0.0479, 8.5656, 0.0368}},
                                                     {"cubic", {3.1652, 0.0415, 9.9411, 0.0424}},
                                                     {"nn", {4.5403, 0.0576, 10.1003, 0.0449}},
                                                     {"pcb_ik", {4.1488, 0.0440, 11.7594, 0.0455}}};
const std::map<std::string, std::array<double, 4>> kThesis42 = {{"linear", {52.66, 34.04, 64.35, 66.87}},
                                                                {"quadratic", {55.66, 70.72, 79.36, 99.88}},
                                                                {"cubic", {56.24, 52.38, 86.49, 99.33}},
                                                                {"nn", {11.78, 21.34, 46.74, 99.55}},
                                                                {"pcb_ik", {51.85, 51.50, 48.15, 62.88}}};
const std::map<std::string, double> kThesis43 = {
    {"linear", 0.0021}, {"quadratic", 0.0021}, {"cubic", 0.0519}, {"nn", 0.0446}, {"pcb_ik", 66.1898}};

std::string DisplayName(const std::string& m) {
  static const std::map<std::string, std::string> names = {{"linear", "Linear"},     {"quadratic", "Quadratic"},
                                                           {"cubic", "Cubic"},       {"nn", "NN"},
                                                           {"pcb_ik", "PCB IK"},     {"ceres_ik", "Synergy IK (Ceres LM)"}};
  const auto it = names.find(m);
  return it == names.end() ? m : it->second;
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

report::Table ErrorTable(const EvaluationResult& r, const char* mode, const std::map<std::string, ThesisRow>* thesis,
                         const std::string& caption, const std::string& label) {
  report::Table t;
  t.caption = caption;
  t.label = label;
  t.header = {"Method", "Distance mean (cm)", "Distance SEM", "Angle mean (deg)", "Angle SEM"};
  if (thesis) t.header.insert(t.header.end(), {"Thesis distance (cm)", "Thesis angle (deg)"});
  for (const auto& m : r.methods) {
    const auto& mr = m.modes.at(mode);
    std::vector<std::string> row = {DisplayName(m.name)};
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

struct Finding {
  std::string claim;
  std::optional<bool> reproduced;  // nullopt: not evaluated
  std::string detail;
};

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
                             DisplayName(bd), vd, *MeanOf(quad, kLabelsEstimated, false), DisplayName(ba), va,
                             *MeanOf(quad, kLabelsEstimated, true));
    }
    out.push_back(f);
  }
  {
    Finding f{"PCB IK has the lowest joint-angle error when the true labels are given (Table 4.1a)", {}, ""};
    if (pcb) {
      const auto [ba, va] = best_of(kLabelsGiven, true);
      f.reproduced = ba == "pcb_ik";
      f.detail = fmt::format("lowest angle error: {} ({:.3f} deg); PCB IK {:.3f} deg", DisplayName(ba), va,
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
    }
    out.push_back(f);
  }
  return out;
}

// Why the quadratic encoding can lose to the linear one, with this run's numbers: a fit
// that is better within the training distribution (random held-out training frames) but
// worse on the other session is a generalisation gap, not a fitting error.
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
    md += "The quadratic fit is the better one within the training distribution and the worse one on the other session: "
          "a generalisation gap, not a fitting error (the fit itself is checked against numpy's lstsq in the tests). "
          "A training session holds few independent hand shapes: each trial keeps one while its contacts scrub (the "
          "thesis's protocol: 41 trials, 4-5 per finger combination), so a combination's quadratic terms are fitted to a "
          "handful of shapes and extrapolate between and beyond them, while the linear map cannot bend away. The leftmost-contact origin adds to it: when the hand turns so that another finger becomes "
          "leftmost, every relative position jumps to a region that training may cover with few frames. The per-combination "
          "table above shows where the gap comes from. See docs/estimation.md for the leave-one-trial-out check.\n";
  } else if (!quad_worse_outside) {
    md += "The quadratic encoding is at least as good as the linear one on the test session.\n";
  } else {
    md += "The quadratic encoding is worse than the linear one even on held-out training frames; that would point to a "
          "fitting problem rather than to generalisation.\n";
  }
  return md;
}

void WriteReport(const EstimationConfig& c, const EvaluationResult& r, const estimation::PoseLayout& layout,
                 const json& provenance, const json& experiment, cli::RunContext& ctx) {
  const fs::path dir = c.report;
  fs::create_directories(dir);
  std::vector<std::pair<std::string, report::Table>> tables;
  tables.emplace_back("table_4_1a", ErrorTable(r, kLabelsGiven, &kThesis41a,
                                               "Table 4.1a: wrist position error and mean joint-angle error, ground-truth finger labels given",
                                               "tab:estimation-4.1a"));
  tables.emplace_back("table_4_1b", ErrorTable(r, kLabelsEstimated, &kThesis41b,
                                               "Table 4.1b: errors with finger labels estimated every frame (generate and test)",
                                               "tab:estimation-4.1b"));
  tables.emplace_back("table_4_1c", ErrorTable(r, kLabelsStreaming, nullptr,
                                               "Table 4.1c (not in the thesis): errors with streaming labels, recomputed only when a new contact id appears",
                                               "tab:estimation-4.1c"));
  {
    report::Table t;
    t.caption = "Table 4.2: finger labelling accuracy (%) per number of fingers in contact, labels estimated every frame";
    t.label = "tab:estimation-4.2";
    t.header = {"Method"};
    for (int k : {2, 3, 4, 5}) t.header.push_back(fmt::format("{} fingers (n = {})", k, FramesWith(r, k)));
    t.header.push_back(fmt::format("All (n = {})", r.frames.size()));
    t.header.insert(t.header.end(), {"Thesis 2", "Thesis 3", "Thesis 4", "Thesis 5"});
    for (const auto& m : r.methods) {
      std::vector<std::string> row = {DisplayName(m.name)};
      for (int k : {2, 3, 4, 5, 0}) {
        const auto a = Accuracy(r, m, kLabelsEstimated, k);
        row.push_back(a ? Num(100 * *a, 2) : "no test frames");
      }
      const auto it = kThesis42.find(m.name);
      for (int k = 0; k < 4; ++k) row.push_back(it == kThesis42.end() ? "—" : Num(it->second[k], 2));
      t.AddRow(row);
    }
    for (int col = 1; col <= 5; ++col) t.BoldBestPerColumn(col, false);
    tables.emplace_back("table_4_2", t);
  }
  {
    report::Table t;
    t.caption = "Table 4.3: computation time per pose (median over repeated runs in one process; labels given), and per frame "
                "with generate-and-test labelling";
    t.label = "tab:estimation-4.3";
    t.header = {"Method", "Per pose (ms)", "Per frame with labelling (ms)", "Thesis per pose (ms)"};
    for (const auto& m : r.methods) {
      const auto it = kThesis43.find(m.name);
      t.AddRow({DisplayName(m.name) + (m.name == "pcb_ik" ? fmt::format(" ({} iterations)", c.pcb_iterations) : ""),
                Num(m.time_per_pose_ms, 5), Num(m.time_per_frame_labelling_ms, 5),
                it == kThesis43.end() ? "—" : Num(it->second, 4)});
    }
    t.BoldBestPerColumn(1);
    t.BoldBestPerColumn(2);
    tables.emplace_back("table_4_3", t);
  }
  std::map<std::string, std::map<std::string, estimation::Smoothness>> smooth;
  {
    report::Table t;
    t.caption = "Smoothness: mean absolute frame-to-frame change of the output (consecutive frames of one trial)";
    t.label = "tab:estimation-smoothness";
    t.header = {"Method", "Angles, labels estimated (deg)", "Wrist, labels estimated (cm)", "Angles, streaming (deg)",
                "Wrist, streaming (cm)", "Angles, labels given (deg)"};
    const auto gt = estimation::MeasureSmoothness(layout, r.truth, r.frames, r.trial);
    t.AddRow({"Ground truth", Num(gt.joint_angle_deg, 4), Num(gt.wrist_cm, 4), Num(gt.joint_angle_deg, 4),
              Num(gt.wrist_cm, 4), Num(gt.joint_angle_deg, 4)});
    for (const auto& m : r.methods) {
      for (const char* mode : {kLabelsGiven, kLabelsEstimated, kLabelsStreaming})
        smooth[m.name][mode] = estimation::MeasureSmoothness(layout, m.modes.at(mode).poses, r.frames, r.trial);
      const auto& s = smooth[m.name];
      t.AddRow({DisplayName(m.name), Num(s.at(kLabelsEstimated).joint_angle_deg, 4), Num(s.at(kLabelsEstimated).wrist_cm, 4),
                Num(s.at(kLabelsStreaming).joint_angle_deg, 4), Num(s.at(kLabelsStreaming).wrist_cm, 4),
                Num(s.at(kLabelsGiven).joint_angle_deg, 4)});
    }
    tables.emplace_back("table_smoothness", t);
  }
  {
    // Not in the thesis: where each method's error comes from (labels given).
    report::Table t;
    t.caption = "Errors per finger combination, labels given: wrist distance (cm) / mean joint-angle error (deg)";
    t.label = "tab:estimation-combinations";
    t.header = {"Combination", "Training frames", "Test frames"};
    for (const auto& m : r.methods) t.header.push_back(DisplayName(m.name));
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
    tables.emplace_back("table_combinations", t);
  }
  for (const auto& [stem, table] : tables)
    for (const auto& p : report::WriteTable(table, dir, stem)) ctx.AddOutput(stem + fs::path(p).extension().string(), p.string());

  // Figures.
  std::vector<std::string> figures;
  const auto [start, len] = FigureSection(r, 150);
  if (len >= 2) {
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
      report::Series s{DisplayName(m.name), {}, {}, {}, "lines", 1};
      report::Series d{DisplayName(m.name), {}, {}, {}, "lines", 1};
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
    for (const auto& p : report::WriteFigure(yaw, dir, "fig-4-6-wrist-yaw")) figures.push_back(p.string());
    for (const auto& p : report::WriteFigure(change, dir, "fig-smoothness")) figures.push_back(p.string());
  }
  if (!r.trace_iterations.empty()) {
    std::vector<double> it(r.trace_iterations.begin(), r.trace_iterations.end());
    report::LineFigure a;
    a.title = "Figure 4.3 (top): PCB IK wrist position error vs iterations (labels given)";
    a.x_label = "iterations";
    a.y_label = "wrist distance (cm)";
    a.series.push_back({"PCB IK", it, r.trace_wrist_cm, {}, "lines", 2});
    a.vertical_lines = {static_cast<double>(c.pcb_iterations)};
    report::LineFigure b = a;
    b.title = "Figure 4.3 (bottom): PCB IK mean joint-angle error vs iterations (labels given)";
    b.y_label = "joint-angle error (deg)";
    b.series[0].y = r.trace_joint_angle_deg;
    for (const auto& p : report::WriteFigure(a, dir, "fig-4-3-pcb-wrist")) figures.push_back(p.string());
    for (const auto& p : report::WriteFigure(b, dir, "fig-4-3-pcb-angle")) figures.push_back(p.string());
  }
  for (const auto& f : figures) ctx.AddOutput(fs::path(f).filename().string(), f);

  // results.json: method -> label mode -> metric -> statistic.
  const auto findings = CheckFindings(r);
  json results;
  results["provenance"] = provenance;
  results["experiment"] = experiment;
  for (const auto& m : r.methods) {
    json& jm = results[m.name];
    for (const char* mode : {kLabelsGiven, kLabelsEstimated, kLabelsStreaming}) {
      const auto& mr = m.modes.at(mode);
      json& j = jm[mode];
      j["wrist_distance_cm"] = Stats(mr.wrist_cm);
      j["joint_angle_deg"] = Stats(mr.joint_angle_deg);
      j["frame_to_frame_joint_angle_deg"] = {{"mean", smooth[m.name][mode].joint_angle_deg}};
      j["frame_to_frame_wrist_cm"] = {{"mean", smooth[m.name][mode].wrist_cm}};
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
      jm["fit"] = {{"num_samples", s.num_samples}, {"num_features", s.num_features}, {"numerical_rank", s.numerical_rank},
                   {"condition_number", s.condition_number}, {"train_rmse_mean", s.train_rmse.mean()}};
    }
    if (r.holdout.contains(m.name)) {
      const auto& h = r.holdout.at(m.name);
      jm["training_holdout"] = {{"fit_frames", h.train_frames}, {"holdout_frames", h.holdout_frames},
                                {"wrist_distance_cm", {{"mean", h.wrist_cm}}}, {"joint_angle_deg", {{"mean", h.joint_angle_deg}}}};
    }
  }
  json thesis;
  for (const auto& [m, row] : kThesis41a)
    thesis[m][kLabelsGiven] = {{"wrist_distance_cm", {{"mean", row.dist_mean}, {"sem", row.dist_sem}}},
                               {"joint_angle_deg", {{"mean", row.angle_mean}, {"sem", row.angle_sem}}},
                               {"time_per_pose_ms", {{"median", kThesis43.at(m)}}}};
  for (const auto& [m, row] : kThesis41b) {
    thesis[m][kLabelsEstimated] = {{"wrist_distance_cm", {{"mean", row.dist_mean}, {"sem", row.dist_sem}}},
                                   {"joint_angle_deg", {{"mean", row.angle_mean}, {"sem", row.angle_sem}}}};
    const auto& acc = kThesis42.at(m);
    thesis[m][kLabelsEstimated]["labelling_accuracy"] = {
        {"2_fingers", acc[0] / 100}, {"3_fingers", acc[1] / 100}, {"4_fingers", acc[2] / 100}, {"5_fingers", acc[3] / 100}};
  }
  results["thesis"] = thesis;
  for (const auto& f : findings)
    results["findings"].push_back({{"finding", f.claim},
                                   {"reproduced", f.reproduced ? json(*f.reproduced) : json(nullptr)},
                                   {"detail", f.detail}});
  const fs::path results_path = dir / "results.json";
  WriteFileAtomic(results_path, results.dump(2) + "\n");
  ctx.AddOutput("results", results_path.string());

  // report.md
  std::string md = "# Hand pose estimation from fingertip positions (thesis chapter 4)\n\n";
  md += fmt::format("Generated by `{}` ({}, commit {}).\n\n", ctx.tool(), provenance.value("tool_version", ""),
                    provenance.value("git_commit", ""));
  md += "## Data\n\n";
  md += fmt::format("- training: `{}` ({} frames{})\n", c.train, r.num_train_frames,
                    experiment.contains("train_written_by") ? ", written by " + experiment["train_written_by"].get<std::string>() : "");
  if (c.loto) md += fmt::format("- leave-one-trial-out within the training session: {} folds\n", r.num_folds);
  else md += fmt::format("- test: `{}`{}\n", c.test,
                         experiment.contains("test_written_by") ? " (written by " + experiment["test_written_by"].get<std::string>() + ")" : "");
  md += fmt::format("- evaluated frames: {} (left out: {} with fewer than 2 contacts, {} with a finger combination not "
                    "recorded in training — the thesis removed the same kinds of frames)\n",
                    r.frames.size(), r.skipped_too_few_contacts, r.skipped_unseen_combination);
  {
    int train_contact_frames = 0;
    for (const auto& [mask, count] : r.train_combination_frames) train_contact_frames += count;
    std::string recorded, transient;
    for (const auto& [mask, count] : r.train_combination_frames) {
      if (std::popcount(static_cast<unsigned>(mask)) < 2) continue;
      const bool kept = count >= c.min_combination_share * train_contact_frames;
      (kept ? recorded : transient) += fmt::format(" {} ({});", CombinationName(mask), count);
    }
    md += fmt::format("- training combinations (>= 2 fingers) counted as recorded (at least {:.1f} % of the {} training frames "
                      "with contact; frames in parentheses):{}\n",
                      100 * c.min_combination_share, train_contact_frames, recorded.empty() ? " none" : recorded);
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
  md += "- SEMs treat frames as independent; consecutive frames (60 Hz) of one gesture are strongly correlated, so the "
        "real uncertainty is larger, and a test session with few gestures is dominated by a few hand shapes.\n";
  md += "\nThe thesis's numbers come from its Vicon + iPad sessions (7,083 training postures, 2,538 test frames, "
        "an i7-2600); ours come from the sessions above and this machine, so compare orderings and ratios, not "
        "absolute values.\n\n";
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
  md += "\nA finding that does not reproduce is reported as it is; no method was tuned towards a finding. Criteria "
        "stated in the findings (>= 98 %, >= 100x) were fixed before any run. Where a finding fails, the numbers above "
        "say by how much; typical reasons are the data (how the test motions differ from the training motions, how "
        "many finger combinations and frames there are, whether joint angles follow a low-dimensional synergy "
        "model, as simulated sessions often do, which favours the PCA-based IK) and the hand model.\n\n";
  md += "## Method notes\n\n"
        "- Encodings: minimum-norm least squares (QR + SVD, numpy-lstsq rank threshold), translation invariance "
        "relative to the leftmost contact, lifted fingers at " + Num(c.lifted_value_in, 2) + " in.\n"
        "- Labels estimated: every injective assignment of contacts to fingers is tested; encodings score by the "
        "distance of the estimated pose to its nearest training pose (radians + metres), NN and both IKs by the "
        "fingertip-space nearest neighbour (§4.3.1, §4.3.3).\n"
        "- PCB IK: " + std::to_string(c.pcb_iterations) + " iterations, compliance 0.1 (translation, per m) and 25 "
        "(synergies, per rad), 3k-3 components, z target = median training fingertip height.\n"
        "- Synergy IK (Ceres LM): our addition; the same parameterisation and targets, Levenberg-Marquardt with "
        "analytic Jacobians from the kinematics module.\n"
        "- Errors: wrist = 3-D distance of the root translation (cm); angle = mean absolute wrapped difference over "
        "the hand's joint angles (root rotation excluded), degrees.\n";
  const fs::path md_path = dir / "report.md";
  WriteFileAtomic(md_path, md);
  ctx.AddOutput("report", md_path.string());

  auto& summary = ctx.summary();
  summary["evaluated_frames"] = r.frames.size();
  summary["folds"] = r.num_folds;
  for (const auto& m : r.methods) {
    summary["methods"][m.name] = {{"labels_given_joint_angle_deg_mean", MeanOf(&m, kLabelsGiven, true).value_or(0.0)},
                                  {"labels_given_wrist_cm_mean", MeanOf(&m, kLabelsGiven, false).value_or(0.0)},
                                  {"labels_estimated_joint_angle_deg_mean", MeanOf(&m, kLabelsEstimated, true).value_or(0.0)},
                                  {"labels_estimated_wrist_cm_mean", MeanOf(&m, kLabelsEstimated, false).value_or(0.0)},
                                  {"time_per_pose_ms", m.time_per_pose_ms}};
  }
  for (const auto& f : findings)
    summary["findings"].push_back({{"finding", f.claim}, {"reproduced", f.reproduced ? json(*f.reproduced) : json(nullptr)}});
}

std::string WrittenBy(const std::string& path) {
  try {
    const io::H5Reader reader(path, estimation::kSessionFormat, estimation::kSessionFormatVersion);
    if (reader.Has("/provenance")) return reader.ReadAttrString("/provenance", "tool");
  } catch (const Error&) {
  }
  return "";
}

void Run(const EstimationConfig& c, cli::RunContext& ctx) {
  if (c.loto == !c.test.empty()) throw UsageError("give exactly one of --test TEST.h5 and --loto");
  if (!fs::exists(c.hand_model))
    throw UsageError("hand model '" + c.hand_model + "' not found (run from the repository root or pass --hand-model)");
  const kinematics::HandModel model = kinematics::HandModel::FromToml(c.hand_model);
  estimation::EvaluationOptions options;
  options.methods = c.methods;
  options.lifted_value_in = c.lifted_value_in;
  options.ridge_lambda = c.ridge;
  options.pose_space.translation_scale_per_cm = c.translation_scale_per_cm;
  options.pose_space.method = c.nn_method == "brute_force" ? estimation::NnMethod::kBruteForce : estimation::NnMethod::kKdTree;
  options.pcb.iterations = c.pcb_iterations;
  options.min_combination_share = c.min_combination_share;
  options.seed = ctx.common().seed;
  options.timing_repeats = c.timing_repeats;
  options.trace_iterations = c.trace_iterations;
  options.trace_frames = c.trace_frames;
  if (const std::string why = options.Validate(); !why.empty()) throw UsageError(why);

  const estimation::TrainingSet train = estimation::ReadSession(c.train, &model);
  Provenance provenance = ctx.MakeProvenance();
  provenance.AddInput(c.train);
  provenance.AddInput(c.hand_model);
  json experiment = {{"train", c.train}, {"loto", c.loto}, {"hand_model", c.hand_model}, {"methods", c.methods},
                     {"pcb_iterations", c.pcb_iterations}, {"lifted_value_in", c.lifted_value_in},
                     {"min_combination_share", c.min_combination_share}};
  if (const auto by = WrittenBy(c.train); !by.empty()) experiment["train_written_by"] = by;
  EvaluationResult result;
  if (c.loto) {
    result = estimation::EvaluateLeaveOneTrialOut(model, train, options);
  } else {
    const estimation::TrainingSet test = estimation::ReadSession(c.test, &model);
    provenance.AddInput(c.test);
    experiment["test"] = c.test;
    if (const auto by = WrittenBy(c.test); !by.empty()) experiment["test_written_by"] = by;
    result = estimation::EvaluateMethods(model, train, test, options);
  }
  experiment["evaluated_frames"] = result.frames.size();
  experiment["skipped_too_few_contacts"] = result.skipped_too_few_contacts;
  experiment["skipped_unseen_combination"] = result.skipped_unseen_combination;
  experiment["folds"] = result.num_folds;
  WriteReport(c, result, train.layout, provenance.ToJson(), experiment, ctx);
}

}  // namespace

cli::CommandSpec EstimationCommand() {
  static EstimationConfig config;
  return {"estimation", "Compare the encodings and baselines of thesis chapter 4.",
          "Trains linear, quadratic and cubic encodings, the nearest-neighbour baseline, PCB IK and a Ceres synergy IK "
          "on --train, evaluates them on --test (or leave-one-trial-out with --loto) with true and estimated finger "
          "labels, and writes Tables 4.1-4.3, Figures 4.3 and 4.6, a smoothness table and figure, results.json and "
          "report.md (with the thesis's numbers side by side) into --report.",
          "handpose-crossval estimation --train sessions/train.h5 --test sessions/test.h5 --report reports/estimation",
          [](CLI::App& app) {
            app.add_option("--train", config.train, "Training session (handpose.session)")->required()->check(cli::ExistingPath());
            app.add_option("--test", config.test, "Test session (handpose.session)")->check(cli::ExistingPath());
            app.add_flag("--loto", config.loto, "Leave one trial out within --train instead of --test");
            app.add_option("--report", config.report, "Output folder")->required();
            app.add_option("--hand-model", config.hand_model, "Hand model TOML (FK for the IK baselines)")->capture_default_str();
            app.add_option("--methods", config.methods, "Methods to run")->capture_default_str()->check(
                CLI::IsMember({"linear", "quadratic", "cubic", "nn", "pcb_ik", "ceres_ik"}));
            app.add_option("--pcb-iterations", config.pcb_iterations, "PCB IK iterations")->capture_default_str()->check(CLI::NonNegativeNumber);
            app.add_option("--timing-repeats", config.timing_repeats, "Timing repeats (median reported)")->capture_default_str()->check(CLI::NonNegativeNumber);
            app.add_option("--trace-iterations", config.trace_iterations, "Iterations shown in Figure 4.3")->capture_default_str()->check(CLI::NonNegativeNumber);
            app.add_option("--trace-frames", config.trace_frames, "Frames averaged in Figure 4.3")->capture_default_str()->check(CLI::NonNegativeNumber);
            app.add_option("--lifted-value", config.lifted_value_in, "Encodings' input value of a lifted finger (in)")->capture_default_str();
            app.add_option("--ridge", config.ridge, "Ridge lambda for the encodings")->capture_default_str()->check(CLI::NonNegativeNumber);
            app.add_option("--translation-scale", config.translation_scale_per_cm, "Labelling pose space: weight of 1 cm vs 1 rad")->capture_default_str();
            app.add_option("--min-combination-share", config.min_combination_share,
                           "A training finger combination counts as recorded from this share of the training contact frames")
                ->capture_default_str()->check(CLI::Range(0.0, 0.99));
            app.add_option("--nn-method", config.nn_method, "Pose-database search: kdtree | brute_force")->capture_default_str()->check(
                CLI::IsMember({"kdtree", "brute_force"}));
          },
          [](cli::RunContext& ctx) { cli::CheckOutputFolder(config.report); Run(config, ctx); }};
}

}  // namespace handpose::crossval
