#include "handpose/eval/grasp_report.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>

#include <fmt/format.h>

#include "handpose/core/atomic_file.hpp"
#include "handpose/core/error.hpp"
#include "handpose/eval/metrics.hpp"
#include "handpose/eval/thesis_numbers.hpp"
#include "handpose/report/figure.hpp"
#include "handpose/report/stats.hpp"
#include "handpose/report/table.hpp"
#include "handpose/io/formats.hpp"
#include "handpose/core/units.hpp"

namespace handpose::eval {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

json Num(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }
double Get(const json& j) { return j.is_number() ? j.get<double>() : kNaN; }

json Vec(const std::vector<double>& v) {
  json a = json::array();
  for (double x : v) a.push_back(Num(x));
  return a;
}
json Mat(const Eigen::MatrixXd& m) {
  json a = json::array();
  for (Eigen::Index r = 0; r < m.rows(); ++r) {
    json row = json::array();
    for (Eigen::Index c = 0; c < m.cols(); ++c) row.push_back(Num(m(r, c)));
    a.push_back(row);
  }
  return a;
}

std::string F3(double v) { return report::FormatNumber(v, 3); }

// The test frames of all folds as one sample set (only what the metrics read).
io::GraspSamples Concatenate(const std::vector<FoldOutput>& folds) {
  io::GraspSamples all;
  const io::GraspSamples& first = folds.front().test;
  all.class_names = first.class_names;
  all.trial_names = first.trial_names;
  all.subject_names = first.subject_names;
  all.object_names = first.object_names;
  all.source = "<merged folds>";
  for (const FoldOutput& f : folds) {
    const io::GraspSamples& s = f.test;
    if (s.class_names != all.class_names || s.trial_names != all.trial_names || s.subject_names != all.subject_names ||
        s.object_names != all.object_names)
      throw InputError::At("fold '" + f.name + "'", "test_samples.h5", "the class, trial, subject and object tables of the other folds",
                           "different tables (folds of another data set?)");
    auto append = [](auto& dst, const auto& src) { dst.insert(dst.end(), src.begin(), src.end()); };
    append(all.label, s.label);
    append(all.trial, s.trial);
    append(all.subject, s.subject);
    append(all.object, s.object);
    append(all.frame_index, s.frame_index);
    append(all.touch_frame, s.touch_frame);
    append(all.time_s, s.time_s);
  }
  return all;
}

Eigen::MatrixXf Stack(const std::vector<FoldOutput>& folds, std::size_t network) {
  Eigen::Index rows = 0;
  for (const auto& f : folds) rows += f.likelihoods[network].rows();
  Eigen::MatrixXf m(rows, folds.front().likelihoods[network].cols());
  Eigen::Index r = 0;
  for (const auto& f : folds) {
    m.middleRows(r, f.likelihoods[network].rows()) = f.likelihoods[network];
    r += f.likelihoods[network].rows();
  }
  return m;
}

json Curve(const AccuracyCurve& c) {
  return {{"x", Vec(c.x)}, {"accuracy", Vec(c.accuracy)}, {"count", c.count}};
}

// The network a combined network is compared against in the t-test (thesis: hand).
std::string BaselineOf(const std::string& network) {
  if (network == "combined") return "hand";
  if (network == "vr-combined") return "vr-hand";
  return "";
}

// Column of `network` in a thesis table, -1 if absent.
int ThesisColumn(const ThesisTable& t, const std::string& network) {
  for (std::size_t k = 0; k < t.networks.size(); ++k)
    if (t.networks[k] == network) return static_cast<int>(k);
  return -1;
}

}  // namespace

std::string NetworkDisplayName(const std::string& n) {
  static const std::map<std::string, std::string> names = {
      {"hand", "Hand Image NN"},        {"gaze", "Gaze NN"},         {"combined", "Combined NN"},
      {"vr-hand", "Hand Position NN"},  {"vr-gaze", "Gaze NN (VR)"}, {"vr-combined", "Combined NN (VR)"},
      {"centroid", "Nearest centroid"}};
  const auto it = names.find(n);
  return it == names.end() ? n : it->second;
}

json GraspResults(std::vector<FoldOutput> folds, const GraspReportOptions& o) {
  if (folds.empty()) throw UsageError("no folds to report");
  std::sort(folds.begin(), folds.end(), [](const auto& a, const auto& b) { return a.index < b.index; });
  const std::vector<std::string> networks = folds.front().networks;
  for (const auto& f : folds)
    if (f.networks != networks)
      throw InputError::At("fold '" + f.name + "'", "fold.json", fmt::format("networks {}", json(networks).dump()), json(f.networks).dump());
  const io::GraspSamples all = Concatenate(folds);
  const int classes = all.num_classes();

  json r;
  r["format"] = io::kGraspResultsFormat;
  r["format_version"] = io::kGraspResultsVersion;
  r["title"] = o.title;
  r["classes"] = all.class_names;
  r["networks"] = networks;
  r["chance_error"] = ChanceError(classes);
  r["frames"] = all.size();
  r["grasp_frames"] = std::count_if(all.label.begin(), all.label.end(), [](int l) { return l != 0; });
  r["grasp_instances"] = GraspInstances(all).size();
  r["group_kind"] = o.group_kind;

  // Per fold (table rows) and the mean over folds (the thesis's Mean row).
  r["folds"] = json::array();
  std::vector<std::vector<double>> fold_error(networks.size()), fold_grasp_error(networks.size());
  for (const auto& f : folds) {
    json jf = {{"name", f.name}, {"index", f.index}, {"frames", f.test.size()}, {"networks", json::object()}, {"info", f.info}};
    for (std::size_t k = 0; k < networks.size(); ++k) {
      const ErrorRates e = ComputeErrors(f.test.label, Argmax(f.likelihoods[k]));
      jf["grasp_frames"] = e.grasp_frames;
      jf["networks"][networks[k]] = {{"error", Num(e.error)}, {"grasp_error", Num(e.grasp_error)}};
      fold_error[k].push_back(e.error);
      fold_grasp_error[k].push_back(e.grasp_error);
    }
    r["folds"].push_back(jf);
  }
  auto finite_mean = [](const std::vector<double>& v) {
    std::vector<double> f;
    for (double x : v)
      if (std::isfinite(x)) f.push_back(x);
    return f.empty() ? kNaN : report::Mean(f);
  };
  for (std::size_t k = 0; k < networks.size(); ++k) {
    const Eigen::MatrixXf l = Stack(folds, k);
    const std::vector<std::int32_t> pred = Argmax(l);
    const ErrorRates pooled = ComputeErrors(all.label, pred);
    json jn;
    jn["mean_error"] = Num(finite_mean(fold_error[k]));
    jn["mean_grasp_error"] = Num(finite_mean(fold_grasp_error[k]));
    jn["pooled_error"] = Num(pooled.error);
    jn["pooled_grasp_error"] = Num(pooled.grasp_error);
    const Eigen::MatrixXd counts = ConfusionCounts(all.label, pred, classes);
    jn["confusion_counts"] = Mat(counts);
    jn["confusion_normalized"] = Mat(NormalizeRows(counts));
    jn["accuracy_normalised_time"] = Curve(AccuracyOverNormalisedTime(all, l, o.steps));
    const AccuracyCurve before = AccuracyBeforeTouch(all, l, o.before_touch_s);
    jn["accuracy_before_touch"] = Curve(before);
    jn["accuracy_stays_above_before_touch_s"] = json::object();
    for (double t : o.thresholds) jn["accuracy_stays_above_before_touch_s"][fmt::format("{:.2f}", t)] = Num(TimeAccuracyStaysAbove(before, t));
    const TouchAccuracy touch = AccuracyAtTouch(all, l);
    jn["touch_accuracy"] = {{"accuracy", Num(touch.accuracy)}, {"instances", touch.instances},
                            {"per_subject", Vec(touch.per_subject)}, {"per_subject_instances", touch.per_subject_instances}};
    jn["area"] = json::array();
    for (int c = 1; c < classes; ++c) {
      if (o.area_class > 0 && c != o.area_class) continue;
      std::int64_t used = 0;
      const Eigen::MatrixXd area = LikelihoodOverNormalisedTime(all, l, c, o.steps, o.area_to_touch, &used);
      jn["area"].push_back({{"class", c}, {"instances", used}, {"to_touch", o.area_to_touch}, {"mean_likelihood", Mat(area)}});
    }
    r["results"][networks[k]] = jn;
  }
  r["subjects"] = all.subject_names;

  r["ttests"] = json::array();
  for (std::size_t k = 0; k < networks.size(); ++k) {
    const std::string base = BaselineOf(networks[k]);
    const auto it = std::find(networks.begin(), networks.end(), base);
    if (base.empty() || it == networks.end()) continue;
    const auto b = static_cast<std::size_t>(it - networks.begin());
    const report::TTestResult t = CompareTrueClassLikelihood(Stack(folds, k), Stack(folds, b), all.label);
    r["ttests"].push_back({{"a", networks[k]}, {"b", base}, {"t", Num(t.t)}, {"dof", t.dof}, {"p_two_sided", Num(t.p_two_sided)},
                           {"mean_difference", Num(t.mean_difference)}, {"frames", all.size()}});
  }

  if (!o.thesis_table.empty()) {
    const ThesisTable* t = FindThesisTable(o.thesis_table);
    if (!t) throw ConfigError(fmt::format("unknown thesis table '{}' (known: {})", o.thesis_table, json(ThesisTableIds()).dump()));
    json jt = {{"id", t->id}, {"caption", t->caption}, {"chance_error", t->chance_error}, {"networks", json::object()},
               {"groups_match", t->error.size() == folds.size()}};
    for (std::size_t k = 0; k < networks.size(); ++k) {
      const int col = ThesisColumn(*t, networks[k]);
      if (col < 0) continue;
      const auto c = static_cast<std::size_t>(col);
      json jn = {{"mean_error", t->mean_error[c]}, {"mean_grasp_error", t->mean_grasp_error[c]}};
      jn["ours_minus_thesis_mean_error"] = Num(Get(r["results"][networks[k]]["mean_error"]) - t->mean_error[c]);
      jn["ours_minus_thesis_mean_grasp_error"] = Num(Get(r["results"][networks[k]]["mean_grasp_error"]) - t->mean_grasp_error[c]);
      std::vector<double> e, g;
      for (std::size_t row = 0; row < t->error.size(); ++row) {
        e.push_back(t->error[row][c]);
        g.push_back(t->grasp_error[row][c]);
      }
      jn["group_error"] = e;
      jn["group_grasp_error"] = g;
      jt["networks"][networks[k]] = jn;
    }
    if (t->id == "6.2" || t->id == "6.3") {
      jt["crossings_ms"] = json::array();
      for (const auto& c : ThesisCrossings()) jt["crossings_ms"].push_back({{"network", c.network}, {"threshold", c.threshold}, {"before_touch_ms", c.before_touch_ms}});
    }
    if (t->id == "7.2") jt["touch_accuracy_user_study"] = kThesisTouchAccuracy;
    r["thesis"] = jt;
  }
  if (!o.extra.empty()) r["extra"] = o.extra;
  r["provenance"] = o.provenance;
  return r;
}

namespace {

// What every part of the report reads, and the figures it has written so far.
struct ReportContext {
  const json& results;      // GraspResults
  const json& per_network;  // results["results"]
  std::vector<std::string> networks, classes;
  const GraspReportOptions& options;
  fs::path dir;
  std::vector<std::string> figures;  // stems, in the order written

  // Renders a figure unless --no-figures; returns the Markdown image link ("" when skipped).
  template <typename Figure>
  std::string AddFigure(const Figure& fig, const std::string& stem) {
    if (!options.figures) return "";
    report::WriteFigure(fig, dir, stem);
    figures.push_back(stem);
    return fmt::format("![{}]({}.png)\n", fig.title, stem);
  }
};

std::string Overview(const ReportContext& ctx) {
  const json& results = ctx.results;
  const auto& classes = ctx.classes;
  return fmt::format("{} frames ({} grasp frames, {} grasp instances) in {} folds (one per held-out {}), {} classes ({}). "
                     "A frame's prediction is the class of highest likelihood. Chance error (uniform guess) = 1 − 1/{} = {}.",
                     results["frames"].get<std::int64_t>(), results["grasp_frames"].get<std::int64_t>(), results["grasp_instances"].get<std::int64_t>(),
                     results["folds"].size(), ctx.options.group_kind == "Fold" ? "fold" : fmt::format("{}", ctx.options.group_kind),
                     classes.size(), json(classes).dump(), classes.size(), F3(results["chance_error"].get<double>()));
}

// Table 6.2-style errors: per held-out group and the mean over groups.
std::string ErrorTableSection(const ReportContext& ctx) {
  const GraspReportOptions& options = ctx.options;
  report::Table table;
  table.caption = options.title + ": prediction error per held-out group (best per row in bold)";
  table.label = "tab:grasp-errors";
  table.header = {"Group", "Metric"};
  for (const auto& n : ctx.networks) table.header.push_back(NetworkDisplayName(n));
  for (const auto& f : ctx.results["folds"]) {
    for (const char* metric : {"error", "grasp_error"}) {
      std::vector<std::string> row = {std::string(metric) == "error" ? options.group_kind + " " + f["name"].get<std::string>() : "",
                                      std::string(metric) == "error" ? "Error" : "Grasp Error"};
      for (const auto& n : ctx.networks) row.push_back(F3(Get(f["networks"][n][metric])));
      table.AddRow(row);
    }
  }
  for (const char* metric : {"mean_error", "mean_grasp_error"}) {
    std::vector<std::string> row = {std::string(metric) == "mean_error" ? "Mean" : "", std::string(metric) == "mean_error" ? "Error" : "Grasp Error"};
    for (const auto& n : ctx.networks) row.push_back(F3(Get(ctx.per_network[n][metric])));
    table.AddRow(row);
  }
  table.BoldBestPerRow(2, true);
  report::WriteTable(table, ctx.dir, "table-errors");
  return "## Error and grasp error\n\nError = fraction of all frames predicted wrongly; grasp error = the same over the frames "
         "labelled as a grasp. Mean = mean over the folds (as in the thesis).\n\n" + table.ToMarkdown();
}

// Ours beside the thesis table: per group where the group counts match, else the means only.
std::string ThesisComparisonSection(const ReportContext& ctx) {
  const json& results = ctx.results;
  const GraspReportOptions& options = ctx.options;
  const json& thesis_results = results["thesis"];
  report::Table table;
  table.caption = fmt::format("Ours against thesis Table {} ({}); difference = ours − thesis", thesis_results["id"].get<std::string>(),
                              thesis_results["caption"].get<std::string>());
  table.label = "tab:grasp-thesis";
  table.header = {"Row", "Metric"};
  std::vector<std::string> compared_networks;
  for (const auto& n : ctx.networks)
    if (thesis_results["networks"].contains(n)) compared_networks.push_back(n);
  for (const auto& n : compared_networks)
    for (const char* what : {"ours", "thesis", "diff"}) table.header.push_back(NetworkDisplayName(n) + " " + what);
  const bool by_group = thesis_results["groups_match"].get<bool>();
  std::vector<std::pair<std::string, int>> rows;  // label, fold index (-1 = mean)
  if (by_group)
    for (std::size_t g = 0; g < results["folds"].size(); ++g) rows.push_back({options.group_kind + " " + results["folds"][g]["name"].get<std::string>() + fmt::format(" / thesis {} {}", options.group_kind, g + 1), static_cast<int>(g)});
  rows.push_back({"Mean", -1});
  for (const auto& [label, g] : rows) {
    for (const char* metric : {"error", "grasp_error"}) {
      std::vector<std::string> row = {std::string(metric) == "error" ? label : "", std::string(metric) == "error" ? "Error" : "Grasp Error"};
      for (const auto& n : compared_networks) {
        double ours, thesis;
        if (g < 0) {
          ours = Get(ctx.per_network[n][std::string("mean_") + metric]);
          thesis = thesis_results["networks"][n][std::string("mean_") + metric].get<double>();
        } else {
          ours = Get(results["folds"][static_cast<std::size_t>(g)]["networks"][n][metric]);
          thesis = thesis_results["networks"][n][std::string("group_") + metric][static_cast<std::size_t>(g)].get<double>();
        }
        row.push_back(F3(ours));
        row.push_back(F3(thesis));
        row.push_back((ours - thesis >= 0 ? "+" : "") + F3(ours - thesis));
      }
      table.AddRow(row);
    }
  }
  report::WriteTable(table, ctx.dir, "table-thesis-comparison");
  return "## Beside the thesis\n\n" + std::string(by_group ? "Groups are matched by position (our i-th fold against the thesis's i-th row); our data are simulated, so only the pattern across networks is comparable, not the individual subjects or objects.\n\n"
                                                           : "The thesis has a different number of groups, so only the Mean rows are compared.\n\n") +
         table.ToMarkdown();
}

std::string TTestSection(const ReportContext& ctx) {
  std::string section = "## Paired t-test on the likelihood of the true class\n\nPer frame, the likelihood the network gives the true class; paired over all test frames (thesis §6.6: combined better than hand image, p < 0.001).\n\n| a | b | frames | mean(a − b) | t | p (two-sided) |\n|---|---|---|---|---|---|\n";
  for (const auto& t : ctx.results["ttests"])
    section += fmt::format("| {} | {} | {} | {:.4f} | {:.3f} | {:.3g} |\n", NetworkDisplayName(t["a"]), NetworkDisplayName(t["b"]), t["frames"].get<std::int64_t>(),
                           Get(t["mean_difference"]), Get(t["t"]), Get(t["p_two_sided"]));
  return section;
}

// Fig. 6.15: one heatmap per network.
std::string ConfusionSection(ReportContext& ctx) {
  const auto& classes = ctx.classes;
  std::string section = "## Normalised confusion matrices (Fig. 6.15)\n\nRows = true class, columns = predicted class; each row sums to 1.\n\n";
  for (const auto& n : ctx.networks) {
    report::HeatmapFigure h;
    h.title = "Normalised confusion: " + NetworkDisplayName(n);
    h.x_label = "predicted";
    h.y_label = "true";
    h.x_tick_labels = classes;
    h.y_tick_labels = classes;
    h.annotate = classes.size() <= 12;
    h.z_min = 0;
    h.z_max = 1;
    for (const auto& row : ctx.per_network[n]["confusion_normalized"]) {
      std::vector<double> v;
      for (const auto& x : row) v.push_back(Get(x));
      h.values.push_back(v);
    }
    section += ctx.AddFigure(h, "confusion-" + n);
  }
  return section;
}

// Fig. 6.16 / 8.3 area plots: the stacked mean likelihood over normalised grasp time.
std::string AreaSection(ReportContext& ctx) {
  const GraspReportOptions& options = ctx.options;
  const auto& classes = ctx.classes;
  std::string section = fmt::format("## Likelihood over normalised grasp time (Fig. {})\n\nEvery instance of the grasp resampled to {} steps {}; the mean likelihood of each class stacked.\n\n",
                                    options.area_to_touch ? "8.3" : "6.16", options.steps, options.area_to_touch ? "from its begin to its touching point" : "from its begin to its end");
  for (const auto& n : ctx.networks) {
    for (const auto& a : ctx.per_network[n]["area"]) {
      const int c = a["class"].get<int>();
      if (a["instances"].get<std::int64_t>() == 0) continue;
      report::LineFigure fig;
      fig.title = fmt::format("{}: mean likelihood during {} ({} instances)", NetworkDisplayName(n), classes[static_cast<std::size_t>(c)], a["instances"].get<std::int64_t>());
      fig.x_label = options.area_to_touch ? "normalised time step (last = touching point)" : "normalised time step";
      fig.y_label = "likelihood (stacked)";
      fig.y_min = 0;
      fig.y_max = 1.0001;
      fig.x_min = 0;  // the steps exactly, no empty strip after the last one
      fig.x_max = std::max(1, options.steps - 1);
      const json& m = a["mean_likelihood"];
      std::vector<double> cum(m.size(), 0.0);
      std::vector<report::Series> layers;
      for (std::size_t cls = 0; cls < classes.size(); ++cls) {
        report::Series ser;
        ser.name = classes[cls];
        ser.style = "filledcurves x1";
        ser.line_width = 1;
        for (std::size_t k = 0; k < m.size(); ++k) {
          cum[k] += Get(m[k][cls]);
          ser.x.push_back(static_cast<double>(k));
          ser.y.push_back(cum[k]);
        }
        layers.push_back(ser);
      }
      // Highest cumulative layer first, so each lower layer is drawn over it.
      fig.series.assign(layers.rbegin(), layers.rend());
      section += ctx.AddFigure(fig, fmt::format("area-{}-class{}", n, c));
    }
  }
  return section;
}

// Fig. 6.17 (accuracy over normalised time) and Fig. 6.18 (before the touching point) with the
// times the accuracy stays above each threshold. `*any_touch`: some grasp has a touching point.
std::string AccuracyOverTimeSection(ReportContext& ctx, bool* any_touch) {
  const json& results = ctx.results;
  const GraspReportOptions& options = ctx.options;
  const json& per_network = ctx.per_network;
  report::LineFigure fig;
  fig.title = "Accuracy during grasps (normalised time)";
  fig.x_label = "normalised time step";
  fig.y_label = "accuracy";
  fig.y_min = 0;
  fig.y_max = 1;
  for (const auto& n : ctx.networks) {
    report::Series ser;
    ser.name = NetworkDisplayName(n);
    for (const auto& x : per_network[n]["accuracy_normalised_time"]["x"]) ser.x.push_back(Get(x));
    for (const auto& y : per_network[n]["accuracy_normalised_time"]["accuracy"]) ser.y.push_back(Get(y));
    fig.series.push_back(ser);
  }
  const std::string normalised_link = ctx.AddFigure(fig, "accuracy-normalised-time");

  report::LineFigure before;
  before.title = fmt::format("Accuracy before the touching point (last {:.0f} ms)", options.before_touch_s * 1000);
  before.x_label = "time to the touching point (ms)";
  before.y_label = "accuracy";
  before.y_min = 0;
  before.y_max = 1;
  before.vertical_lines = {0.0};
  bool any = false;
  for (const auto& n : ctx.networks) {
    report::Series ser;
    ser.name = NetworkDisplayName(n);
    ser.style = "linespoints";
    const json& c = per_network[n]["accuracy_before_touch"];
    for (std::size_t k = 0; k < c["x"].size(); ++k) {
      ser.x.push_back(Get(c["x"][k]) * 1000);
      ser.y.push_back(Get(c["accuracy"][k]));
      any = any || c["count"][k].get<std::int64_t>() > 0;
    }
    before.series.push_back(ser);
  }
  *any_touch = any;
  std::string section = "## Accuracy over time (Fig. 6.17, 6.18)\n\n" + normalised_link;
  if (!any) {
    section += "\nNo grasp in these data has a known touching point, so Fig. 6.18 and the touch accuracy are not computed.\n";
    return section;
  }
  section += ctx.AddFigure(before, "accuracy-before-touch") + "\n";
  section += "Time before the touching point from which the accuracy stays at or above the threshold up to the touching point:\n\n| network |";
  for (double t : options.thresholds) section += fmt::format(" ≥ {:.1f} (ms) |", t);
  section += "\n|---|";
  for (std::size_t k = 0; k < options.thresholds.size(); ++k) section += "---|";
  section += "\n";
  for (const auto& n : ctx.networks) {
    section += "| " + NetworkDisplayName(n) + " |";
    for (double t : options.thresholds) {
      const double v = Get(per_network[n]["accuracy_stays_above_before_touch_s"][fmt::format("{:.2f}", t)]);
      section += std::isfinite(v) ? fmt::format(" {:.0f} |", v * 1000) : " never |";
    }
    section += "\n";
  }
  if (results.contains("thesis") && results["thesis"].contains("crossings_ms")) {
    section += "\nThesis (§6.6, Fig. 6.18, controlled experiment):";
    for (const auto& c : results["thesis"]["crossings_ms"])
      section += fmt::format(" {} passes {:.1f} at {:.0f} ms;", NetworkDisplayName(c["network"]), c["threshold"].get<double>(), c["before_touch_ms"].get<double>());
    section += "\n";
  }
  return section;
}

// Accuracy at the touching point (§8.2), overall and per subject.
std::string TouchAccuracySection(const ReportContext& ctx) {
  const json& per_network = ctx.per_network;
  report::Table touch;
  touch.caption = "Prediction accuracy at the touching point (thesis §8.2: 0.876 in the VR user study)";
  touch.label = "tab:grasp-touch";
  touch.header = {"Subject"};
  for (const auto& n : ctx.networks) touch.header.push_back(NetworkDisplayName(n));
  const auto subjects = ctx.results["subjects"].get<std::vector<std::string>>();
  for (std::size_t subject = 0; subject < subjects.size(); ++subject) {
    std::vector<std::string> row = {subjects[subject]};
    bool has_instances = false;
    for (const auto& n : ctx.networks) {
      row.push_back(F3(Get(per_network[n]["touch_accuracy"]["per_subject"][subject])));
      has_instances = has_instances || per_network[n]["touch_accuracy"]["per_subject_instances"][subject].get<std::int64_t>() > 0;
    }
    if (has_instances) touch.AddRow(row);
  }
  std::vector<std::string> all_row = {"All"};
  for (const auto& n : ctx.networks) all_row.push_back(F3(Get(per_network[n]["touch_accuracy"]["accuracy"])));
  touch.AddRow(all_row);
  touch.BoldBestPerRow(1, false);
  report::WriteTable(touch, ctx.dir, "table-touch");
  return "## Accuracy at the touching point (§8.2)\n\n" + touch.ToMarkdown();
}

// A short reading, generated from the numbers above.
std::string ReadingSection(const ReportContext& ctx) {
  const json& results = ctx.results;
  const json& per_network = ctx.per_network;
  const auto& networks = ctx.networks;
  std::string section = "## Reading\n\n";
  auto mean_of = [&](const std::string& n, const char* m) { return Get(per_network[n][m]); };
  std::string best_error, best_grasp_error;
  for (const auto& n : networks) {
    if (best_error.empty() || mean_of(n, "mean_error") < mean_of(best_error, "mean_error")) best_error = n;
    if (best_grasp_error.empty() || mean_of(n, "mean_grasp_error") < mean_of(best_grasp_error, "mean_grasp_error")) best_grasp_error = n;
  }
  section += fmt::format("- Lowest mean error: {} ({}); lowest mean grasp error: {} ({}).\n", NetworkDisplayName(best_error),
                         F3(mean_of(best_error, "mean_error")), NetworkDisplayName(best_grasp_error),
                         F3(mean_of(best_grasp_error, "mean_grasp_error")));
  const double chance = results["chance_error"].get<double>();
  for (const auto& n : networks)
    section += fmt::format("- {}: mean error {} {} chance ({}).\n", NetworkDisplayName(n), F3(mean_of(n, "mean_error")),
                           mean_of(n, "mean_error") < chance ? "below" : "NOT below", F3(chance));
  // A network that answers one class on every test frame has learnt nothing, however its
  // error compares; say so before any comparison is read.
  for (const auto& n : networks) {
    const json& counts = per_network[n]["confusion_counts"];
    std::vector<double> predicted(counts.size(), 0.0);
    for (const auto& row : counts)
      for (std::size_t c = 0; c < row.size() && c < predicted.size(); ++c) predicted[c] += row[c].get<double>();
    const auto nonzero = std::count_if(predicted.begin(), predicted.end(), [](double v) { return v > 0; });
    if (nonzero == 1) {
      const auto c = static_cast<std::size_t>(std::find_if(predicted.begin(), predicted.end(), [](double v) { return v > 0; }) - predicted.begin());
      section += fmt::format("- **DEGENERATE: {} answers {} on every test frame**; its figures and the comparisons with it below carry no information.\n",
                             NetworkDisplayName(n), results["classes"][c].get<std::string>());
    }
  }
  for (const auto& t : results["ttests"]) {
    const double p = Get(t["p_two_sided"]), d = Get(t["mean_difference"]);
    section += fmt::format("- {} vs {}: the true class gets {} likelihood on average (mean difference {:+.4f}, p = {:.3g}); the thesis found the combined network significantly better (p < 0.001): {}.\n",
                           NetworkDisplayName(t["a"]), NetworkDisplayName(t["b"]), d > 0 ? "more" : "less", d, p,
                           d > 0 && p < 0.001 ? "reproduced" : "not reproduced");
  }
  if (results.contains("thesis")) {
    const json& t = results["thesis"];
    for (const auto& n : networks) {
      if (!t["networks"].contains(n)) continue;
      section += fmt::format("- {}: mean error {} vs thesis {} (difference {:+.3f}); mean grasp error {} vs {} ({:+.3f}).\n", NetworkDisplayName(n),
                             F3(mean_of(n, "mean_error")), F3(t["networks"][n]["mean_error"].get<double>()), Get(t["networks"][n]["ours_minus_thesis_mean_error"]),
                             F3(mean_of(n, "mean_grasp_error")), F3(t["networks"][n]["mean_grasp_error"].get<double>()),
                             Get(t["networks"][n]["ours_minus_thesis_mean_grasp_error"]));
    }
    // The thesis's ordering of the networks by mean error.
    std::vector<std::string> ours_order, thesis_order;
    for (const auto& n : networks)
      if (t["networks"].contains(n)) ours_order.push_back(n);
    thesis_order = ours_order;
    std::sort(ours_order.begin(), ours_order.end(), [&](const std::string& a, const std::string& b) { return mean_of(a, "mean_error") < mean_of(b, "mean_error"); });
    std::sort(thesis_order.begin(), thesis_order.end(), [&](const std::string& a, const std::string& b) {
      return t["networks"][a]["mean_error"].get<double>() < t["networks"][b]["mean_error"].get<double>();
    });
    if (ours_order.size() > 1)
      section += fmt::format("- Ranking by mean error: ours {}, thesis {}: {}.\n", json(ours_order).dump(), json(thesis_order).dump(),
                             ours_order == thesis_order ? "same order" : "different order");
  }
  return section;
}

}  // namespace

json WriteGraspReport(const std::vector<FoldOutput>& folds, const GraspReportOptions& options, const fs::path& dir) {
  const json results = GraspResults(folds, options);
  fs::create_directories(dir);
  ReportContext ctx{results, results["results"], results["networks"].get<std::vector<std::string>>(), results["classes"].get<std::vector<std::string>>(),
                    options, dir, {}};
  std::vector<std::string> paragraphs;  // of report.md
  paragraphs.push_back("# " + options.title);
  paragraphs.push_back(Overview(ctx));
  paragraphs.push_back(ErrorTableSection(ctx));
  if (results.contains("thesis")) paragraphs.push_back(ThesisComparisonSection(ctx));
  if (!results["ttests"].empty()) paragraphs.push_back(TTestSection(ctx));
  paragraphs.push_back(ConfusionSection(ctx));
  paragraphs.push_back(AreaSection(ctx));
  bool any_touch = false;
  paragraphs.push_back(AccuracyOverTimeSection(ctx, &any_touch));
  if (any_touch) paragraphs.push_back(TouchAccuracySection(ctx));
  paragraphs.push_back(ReadingSection(ctx));
  if (results.contains("extra") && !results["extra"].empty()) paragraphs.push_back("## Additional results\n\n```json\n" + results["extra"].dump(2) + "\n```");
  paragraphs.push_back("## Files\n\n`results.json` (every number above and the per-fold training info), `config.toml` (the merged configuration), `provenance.json`, "
                       "tables as `.md/.csv/.tex`, figures as `.png/.svg` (with their gnuplot `.gp` and `.dat`).");

  std::string text;
  for (const auto& p : paragraphs) text += p + "\n\n";
  WriteFileAtomic(dir / "report.md", text);
  json out = results;
  out["figures"] = ctx.figures;
  WriteFileAtomic(dir / "results.json", out.dump(1) + "\n");
  WriteFileAtomic(dir / "config.toml", options.config_toml);
  WriteFileAtomic(dir / "provenance.json", options.provenance.dump(2) + "\n");
  return out;
}

}  // namespace handpose::eval
