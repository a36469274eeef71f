#include "commands.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <optional>

#include <fmt/format.h>

#include "handpose/core/atomic_file.hpp"
#include "handpose/core/error.hpp"
#include "handpose/core/logging.hpp"
#include "handpose/gaze/analysis.hpp"
#include "handpose/gaze/prepare.hpp"
#include "handpose/gaze/segmentation.hpp"
#include "handpose/io/h5_file.hpp"
#include "handpose/report/figure.hpp"
#include "handpose/report/stats.hpp"
#include "handpose/report/table.hpp"
#include "handpose/io/formats.hpp"

namespace handpose::analyze {
namespace fs = std::filesystem;
using cli::CommandSpec;
using cli::RunContext;

namespace {

io::OutOfFramePolicy ParseOutOfFrame(const std::string& s) {
  if (s == "error") return io::OutOfFramePolicy::kError;
  if (s == "keep") return io::OutOfFramePolicy::kKeep;
  if (s == "clamp") return io::OutOfFramePolicy::kClamp;
  if (s == "invalidate") return io::OutOfFramePolicy::kInvalidate;
  throw UsageError(fmt::format("--gaze-outside: expected error, keep, clamp or invalidate, got '{}'", s));
}

std::vector<gaze::GraspRecording> LoadAll(const std::string& dir, const gaze::RecordingLoadOptions& o) {
  std::vector<gaze::GraspRecording> out;
  for (const fs::path& d : gaze::FindGraspRecordings(dir))
    out.push_back(gaze::LoadGraspRecording(gaze::ReadGraspRecordingDescriptor(d), o));
  return out;
}

// --- gaze-lead ------------------------------------------------------------------------

struct LeadConfig {
  std::string dir, out, onset = "dwell", method = "idt", gaze_outside = "invalidate";
  double velocity_deg_s = 30, dispersion_deg = 1.5, min_duration_s = 0.1, max_gap_s = 0.075;
  double min_confidence = 0.6, margin_deg = 2.0, max_excursion_s = 0.1, max_touch_gap_s = 0.5, lookback_s = 2.0;
  std::int64_t hold_frames = 12;
  bool figures = true;
};

void RunGazeLead(const LeadConfig& c, RunContext& ctx) {
  gaze::GazeLeadOptions o;
  o.fixations.method = gaze::ParseFixationMethod(c.method);
  o.fixations.ivt = {c.velocity_deg_s, c.min_duration_s, c.max_gap_s};
  o.fixations.idt = {c.dispersion_deg, c.min_duration_s, c.max_gap_s};
  o.min_confidence = c.min_confidence;
  o.onset = gaze::ParseLeadOnset(c.onset);
  o.box_margin_deg = c.margin_deg;
  o.max_excursion_s = c.max_excursion_s;
  o.lookback_s = c.lookback_s;
  o.max_touch_gap_s = c.max_touch_gap_s;
  o.box_hold_frames = c.hold_frames;
  gaze::RecordingLoadOptions lo;
  lo.out_of_frame = ParseOutOfFrame(c.gaze_outside);
  std::vector<gaze::GazeLead> leads;
  for (const auto& rec : LoadAll(c.dir, lo)) {
    auto l = gaze::MeasureGazeLeads(rec, o);
    leads.insert(leads.end(), l.begin(), l.end());
  }
  std::vector<double> values;
  std::size_t censored = 0;
  for (const auto& l : leads)
    if (l.found) {
      values.push_back(l.lead_s);
      censored += l.censored;
    }
  const fs::path out = c.out.empty() ? fs::path(c.dir) / "analysis" : fs::path(c.out);
  std::string csv = "trial,grasp,object,begin_s,touch_s,fixation_start_s,lead_s,found,censored\n";
  report::Table table;
  table.caption = fmt::format("Gaze lead: first fixation ({}) on the target object to the touching point", c.method);
  table.label = "tab:gaze-lead";
  table.header = {"#", "trial", "grasp", "touch (s)", "first fixation (s)", "lead (s)"};
  for (std::size_t i = 0; i < leads.size(); ++i) {
    const auto& l = leads[i];
    csv += fmt::format("{},{},{},{:.4f},{:.4f},{:.4f},{:.4f},{},{}\n", l.trial, l.grasp, l.object, l.begin_s, l.touch_s,
                       l.fixation_start_s, l.lead_s, l.found ? 1 : 0, l.censored ? 1 : 0);
    table.AddRow({std::to_string(i + 1), l.trial, l.grasp, report::FormatNumber(l.touch_s, 3),
                  report::FormatNumber(l.fixation_start_s, 3),
                  report::FormatNumber(l.lead_s, 3) + (l.censored ? " (censored)" : "")});
  }
  WriteFileAtomic(out / "gaze_lead.csv", csv);
  auto& j = ctx.summary();
  j["grasps"] = leads.size();
  j["found"] = values.size();
  j["censored"] = censored;
  j["method"] = c.method;
  if (!values.empty()) {
    j["mean_lead_s"] = report::Mean(values);
    j["median_lead_s"] = report::Median(values);
    if (values.size() >= 2) j["sd_lead_s"] = report::SampleStdDev(values);
    table.AddRow({"mean", "", "", "", "", report::FormatNumber(report::Mean(values), 3)});
    LogInfo("gaze lead over {} of {} grasps: mean {:.3f} s, median {:.3f} s (thesis §5.1: 0.726 s)", values.size(),
            leads.size(), report::Mean(values), report::Median(values));
  } else {
    LogWarn("no grasp with a fixation on its target object");
  }
  for (const auto& p : report::WriteTable(table, out, "gaze-lead-table")) ctx.AddOutput("table_" + p.extension().string().substr(1), p.string());
  ctx.AddOutput("csv", (out / "gaze_lead.csv").string());
  if (!c.figures || values.empty()) return;
  // Figure 5.2: one bar per grasp, and the distribution as a histogram.
  report::LineFigure bars;
  bars.title = "Delay between gaze and grasp";
  bars.x_label = "grasp";
  bars.y_label = "gaze lead (s)";
  report::Series s{"lead", {}, {}, {}, "boxes", 1};
  double k = 0;
  for (const auto& l : leads)
    if (l.found) {
      s.x.push_back(++k);
      s.y.push_back(l.lead_s);
    }
  bars.series.push_back(s);
  bars.series.push_back({fmt::format("mean {:.3f} s", report::Mean(values)), {0.5, k + 0.5},
                         {report::Mean(values), report::Mean(values)}, {}, "lines", 2});
  bars.series.front().line_width = 1;
  bars.x_min = 0;
  bars.x_max = k + 1;
  bars.y_min = 0;
  bars.y_max = std::max(1.0, *std::max_element(values.begin(), values.end()) * 1.15);
  for (const auto& p : report::WriteFigure(bars, out, "gaze-lead")) ctx.AddOutput("figure_" + p.extension().string().substr(1), p.string());
  report::LineFigure hist;
  hist.title = "Gaze lead distribution";
  hist.x_label = "gaze lead (s)";
  hist.y_label = "grasps";
  const double bin = 0.1;
  const int nb = static_cast<int>(std::ceil(*std::max_element(values.begin(), values.end()) / bin)) + 1;
  report::Series h{"grasps", {}, {}, {}, "boxes", 1};
  for (int b = 0; b < nb; ++b) {
    h.x.push_back((b + 0.5) * bin);
    h.y.push_back(static_cast<double>(std::count_if(values.begin(), values.end(), [&](double v) {
      return v >= b * bin && v < (b + 1) * bin;
    })));
  }
  hist.series.push_back(h);
  hist.vertical_lines = {report::Mean(values)};
  hist.y_min = 0;
  hist.y_max = *std::max_element(h.y.begin(), h.y.end()) + 1;
  report::WriteFigure(hist, out, "gaze-lead-hist");
}

// --- heatmaps -------------------------------------------------------------------------

struct HeatConfig {
  std::string dir, out, gaze_outside = "invalidate";
  int steps = 48, tile_width = 160, columns = 8;
  double sigma_px = 6, min_confidence = 0.6;
  bool frames = true;
};

void RunHeatmaps(const HeatConfig& c, RunContext& ctx) {
  gaze::RecordingLoadOptions lo;
  lo.out_of_frame = ParseOutOfFrame(c.gaze_outside);
  const auto recs = LoadAll(c.dir, lo);
  gaze::HeatmapOptions o;
  o.time_steps = c.steps;
  o.tile_width_px = c.tile_width;
  o.sigma_px = c.sigma_px;
  o.min_confidence = c.min_confidence;
  o.mean_frames = c.frames;
  const auto maps = gaze::AccumulateHeatmaps(recs, recs.front().descriptor.class_names, o);
  const fs::path out(c.out);
  io::H5Writer h5(out / "heatmaps.h5", io::kGazeHeatmapsFormat, io::kGazeHeatmapsVersion);
  h5.WriteStrings("classes/names", recs.front().descriptor.class_names);
  nlohmann::json per = nlohmann::json::object();
  for (const auto& m : maps) {
    per[m.grasp] = m.num_instances;
    if (m.num_instances == 0) {
      LogWarn("{}: no instance; no heat map", m.grasp);
      continue;
    }
    const fs::path png = out / fmt::format("heatmap_{}.png", m.grasp);
    gaze::WriteImage(png, gaze::RenderHeatmapMosaic(m, c.columns));
    ctx.AddOutput("heatmap_" + m.grasp, png.string());
    std::vector<float> flat;
    for (const auto& s : m.heat) flat.insert(flat.end(), s.begin(), s.end());
    h5.WriteArray<float>("heat/" + m.grasp, flat.data(),
                         {static_cast<hsize_t>(m.heat.size()), static_cast<hsize_t>(m.height_px),
                          static_cast<hsize_t>(m.width_px)}, "1/px^2");
    h5.SetAttr("heat/" + m.grasp, "instances", static_cast<std::int64_t>(m.num_instances));
  }
  Provenance prov = ctx.MakeProvenance();
  for (const auto& r : recs) prov.AddInput(r.descriptor.path);
  h5.WriteProvenance(prov);
  h5.Commit();
  ctx.AddOutput("heatmaps_h5", (out / "heatmaps.h5").string());
  ctx.summary()["instances"] = per;
  ctx.summary()["recordings"] = recs.size();
}

// --- prepare --------------------------------------------------------------------------

struct PrepConfig {
  std::string dir, out, segmenter, detector_cfg, detector_weights, gaze_outside = "invalidate", resampling = "mean";
  int image_size = 64, crop_size = 0, detector_class = 0;
  double crop_fraction = 0.5, min_confidence = 0.6, max_overrun_s = 0.5;
  std::size_t box_hold = 0;
  bool no_images = false;
};

void RunPrepare(const PrepConfig& c, RunContext& ctx) {
  gaze::PrepareOptions o;
  o.images = !c.no_images;
  o.image_size_px = c.image_size;
  o.crop_size_px = c.crop_size;
  o.crop_fraction = c.crop_fraction;
  o.segmenter = c.segmenter;
  o.min_confidence = c.min_confidence;
  if (c.resampling == "mean") o.resampling = gaze::FrameResampling::kIntervalMean;
  else if (c.resampling == "nearest") o.resampling = gaze::FrameResampling::kNearestValid;
  else throw UsageError("--resampling: expected mean or nearest, got '" + c.resampling + "'");
  o.box_hold_frames = c.box_hold;
  o.load.out_of_frame = ParseOutOfFrame(c.gaze_outside);
  o.load.max_gaze_overrun_s = c.max_overrun_s;
  o.detector_cfg = c.detector_cfg;
  o.detector_weights = c.detector_weights;
  o.detector_class = c.detector_class;
  gaze::PrepareSummary sum;
  io::GraspSamples s = gaze::PrepareGraspSamples(gaze::FindGraspRecordings(c.dir), o, &sum);
  Provenance prov = ctx.MakeProvenance();
  prov.inputs = s.provenance.inputs;
  if (!c.segmenter.empty()) prov.AddInput(c.segmenter);
  s.provenance = prov;
  io::WriteGraspSamples(c.out, s);
  auto& j = ctx.summary();
  j["recordings"] = sum.recordings.size();
  j["frames"] = sum.frames;
  j["grasp_frames"] = sum.grasp_frames;
  j["gaze_valid_frames"] = sum.gaze_valid_frames;
  j["crops_without_hand"] = sum.crops_without_hand;
  j["has_crops"] = s.has_crops();
  ctx.AddOutput("samples", c.out);
}

struct VrConfig {
  std::string recording, leap, gaze3d, annotations, out, trial, subject, object;
  std::vector<std::string> classes;
  double fps = 30, min_confidence = 0.6, normal_offset_mm = 1.0;
};

void RunPrepareVr(const VrConfig& c, RunContext& ctx) {
  gaze::VrRecordingInput in;
  if (!c.recording.empty()) in = gaze::ReadVrRecordingDescriptor(c.recording);
  // Flags given on the command line override the descriptor's entries.
  if (!c.leap.empty()) in.leap = c.leap;
  if (!c.gaze3d.empty()) in.gaze3d = c.gaze3d;
  if (!c.annotations.empty()) in.annotations = c.annotations;
  if (!c.trial.empty()) in.trial = c.trial;
  if (!c.subject.empty()) in.subject = c.subject;
  if (!c.object.empty()) in.object = c.object;
  if (!c.classes.empty()) in.class_names = c.classes;
  for (const auto& [flag, value] : {std::pair{"--leap", &in.leap}, {"--gaze3d", &in.gaze3d}, {"--annotations", &in.annotations}})
    if (value->empty()) throw UsageError(fmt::format("prepare-vr: give a recording (recording.toml or its folder) or {}", flag));
  gaze::VrPrepareOptions o;
  o.fps = c.fps;
  o.min_confidence = c.min_confidence;
  o.leap.normal_offset_mm = c.normal_offset_mm;
  gaze::PrepareSummary sum;
  io::GraspSamples s = gaze::PrepareVrSamples(in, o, &sum);
  Provenance prov = ctx.MakeProvenance();
  prov.inputs = s.provenance.inputs;
  s.provenance = prov;
  io::WriteGraspSamples(c.out, s);
  ctx.summary()["rows"] = sum.frames;
  ctx.summary()["grasp_rows"] = sum.grasp_frames;
  ctx.summary()["rejected_grasps"] = sum.rejected_grasps;
  ctx.summary()["rejected_rows"] = sum.rejected_rows;
  if (sum.rejected_grasps > 0)
    LogInfo("{}: {} rejected grasps ({} rows) left out (annotations' reject column)", c.annotations, sum.rejected_grasps,
            sum.rejected_rows);
  ctx.AddOutput("samples", c.out);
}

// --- train-segmenter ------------------------------------------------------------------

struct SegConfig {
  std::string dir, out, truth;
  int frames = 8, trees = 40, depth = 14, work_width = 160;
};

// Masks from a handpose-synth truth file (TRUTH/<trial>.h5, frames/hand_mask_bits:
// N x H x ceil(W/8) bytes, numpy.unpackbits order, i.e. most significant bit first).
std::optional<std::vector<gaze::Image>> TruthMasks(const fs::path& truth_dir, const std::string& trial,
                                                    const std::vector<std::int64_t>& frames) {
  const fs::path file = truth_dir / (trial + ".h5");
  if (truth_dir.empty() || !fs::exists(file)) return std::nullopt;
  const io::H5Reader r(file, io::kSynthGraspTruthFormat, io::kSynthGraspTruthFormatVersion);
  const auto bits = r.ReadArray<std::uint8_t>("frames/hand_mask_bits");
  if (bits.dims.size() != 3) throw InputError::At(file.string(), "frames/hand_mask_bits", "N x H x W/8", "another shape");
  const int width = static_cast<int>(r.ReadAttrInt("frames/hand_mask_bits", "width"));
  const auto n = static_cast<std::int64_t>(bits.dims[0]);
  const int h = static_cast<int>(bits.dims[1]), wb = static_cast<int>(bits.dims[2]);
  if ((width + 7) / 8 != wb) throw InputError::At(file.string(), "frames/hand_mask_bits", "ceil(width / 8) bytes a row", std::to_string(wb));
  std::vector<gaze::Image> out;
  for (std::int64_t k : frames) {
    if (k < 0 || k >= n) throw InputError::At(file.string(), fmt::format("frame {}", k), fmt::format("< {} frames", n), "beyond");
    gaze::Image m = gaze::Image::Zeros(width, h, 1);
    const std::uint8_t* p = bits.data.data() + static_cast<std::size_t>(k) * h * wb;
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < width; ++x) m.at(x, y) = (p[y * wb + x / 8] >> (7 - x % 8)) & 1;
    out.push_back(std::move(m));
  }
  return out;
}

void RunTrainSegmenter(const SegConfig& c, RunContext& ctx) {
  if (c.frames < 1) throw UsageError("--frames must be >= 1");
  std::vector<gaze::Image> frames, masks;
  const fs::path truth_dir = !c.truth.empty() ? fs::path(c.truth)
                             : fs::exists(fs::path(c.dir) / "truth") ? fs::path(c.dir) / "truth" : fs::path();
  for (const fs::path& dpath : gaze::FindGraspRecordings(c.dir)) {
    const auto d = gaze::ReadGraspRecordingDescriptor(dpath);
    if (d.hand_masks.empty() && truth_dir.empty()) continue;
    const gaze::VideoInfo info = gaze::ProbeVideo(d.video, {d.video_timestamps, d.video_fps, d.video_start_s});
    // Evenly spaced frames that have a mask file.
    std::vector<std::int64_t> wanted;
    for (int i = 0; i < c.frames; ++i) wanted.push_back((2 * i + 1) * info.num_frames / (2 * c.frames));
    const auto truth = d.hand_masks.empty() ? TruthMasks(truth_dir, d.trial, wanted) : std::nullopt;
    if (d.hand_masks.empty() && !truth) continue;
    gaze::VideoReader reader(d.video);
    gaze::Image f;
    std::size_t w = 0;
    while (w < wanted.size() && reader.Next(&f)) {
      if (reader.position() - 1 != wanted[w]) continue;
      if (truth) {
        frames.push_back(f);
        masks.push_back((*truth)[w++]);
        continue;
      }
      const fs::path m = d.hand_masks / fmt::vformat(d.hand_mask_pattern, fmt::make_format_args(wanted[w]));
      ++w;
      if (!fs::exists(m)) continue;
      frames.push_back(f);
      masks.push_back(gaze::ReadMask(m));
    }
  }
  if (frames.empty())
    throw InputError::At(c.dir, "", "recordings with hand_masks and mask files for the chosen frames", "none");
  gaze::SegmenterOptions o;
  o.num_trees = c.trees;
  o.max_depth = c.depth;
  o.work_width_px = c.work_width;
  o.seed = ctx.common().seed;
  const auto seg = gaze::HandSegmenter::Train(frames, masks, o);
  seg.Save(c.out);
  ctx.summary()["training_frames"] = frames.size();
  ctx.AddOutput("segmenter", c.out);
}

}  // namespace

std::vector<CommandSpec> Commands() {
  static LeadConfig lead;
  static HeatConfig heat;
  static PrepConfig prep;
  static VrConfig vr;
  static SegConfig seg;
  std::vector<CommandSpec> out;
  out.push_back({"gaze-lead", "Gaze lead: first fixation on the target object -> touching point, per grasp.",
                 "Per annotated grasp, walks back from the touching point while the gaze stays on the target object's box "
                 "(grown by --box-margin degrees; off-target gaze in the last --max-touch-gap s before contact is skipped) "
                 "and reports touch - the start of that final look (thesis §5.1, ""mean 0.726 s). Writes gaze_lead.csv, a table (md/csv/tex) and figures (bars per grasp as fig. 5.2, "
                 "and a histogram, PNG+SVG).",
                 "handpose-analyze gaze-lead recordings/ --out reports/gaze-lead --json",
                 [](CLI::App& app) {
                   app.add_option("dir", lead.dir, "Recording folder (recording.toml) or a folder of them")
                       ->required()->check(cli::ExistingPath());
                   app.add_option("--out", lead.out, "Output folder (default DIR/analysis)");
                   app.add_option("--onset", lead.onset, "Look onset: dwell (first sample of the final dwell on the box) or fixation")
                       ->capture_default_str();
                   app.add_option("--method", lead.method, "Fixation detector for --onset fixation: idt or ivt")->capture_default_str();
                   app.add_option("--velocity-threshold", lead.velocity_deg_s, "I-VT threshold (deg/s)")->capture_default_str();
                   app.add_option("--dispersion-threshold", lead.dispersion_deg, "I-DT threshold (deg)")->capture_default_str();
                   app.add_option("--min-duration", lead.min_duration_s, "Shortest fixation (s)")->capture_default_str();
                   app.add_option("--max-gap", lead.max_gap_s, "Largest sample gap inside a fixation (s)")->capture_default_str();
                   app.add_option("--min-confidence", lead.min_confidence, "Gaze confidence threshold")->capture_default_str();
                   app.add_option("--box-margin", lead.margin_deg, "Gaze this far outside the box still counts (deg)")->capture_default_str();
                   app.add_option("--max-excursion", lead.max_excursion_s, "Out-of-box gaze tolerated inside a dwell (s)")->capture_default_str();
                   app.add_option("--max-touch-gap", lead.max_touch_gap_s, "Off-target gaze skipped just before the touch (s)")->capture_default_str();
                   app.add_option("--lookback", lead.lookback_s, "Earliest look onset before the grasp begin (s)")->capture_default_str();
                   app.add_option("--box-hold", lead.hold_frames, "Use a box this many frames away if missing")->capture_default_str();
                   app.add_option("--gaze-outside", lead.gaze_outside, "Gaze outside the image: error|keep|clamp|invalidate")->capture_default_str();
                   app.add_flag("!--no-figures", lead.figures, "Skip the gnuplot figures");
                 },
                 [](RunContext& ctx) {
                   handpose::cli::CheckOutputFolder(lead.out.empty() ? fs::path(lead.dir) / "analysis" : fs::path(lead.out));
                   RunGazeLead(lead, ctx);
                 }});
  out.push_back({"heatmaps", "Average gaze heat maps per grasp over normalised time steps (figs. 6.4-6.8).",
                 "Normalises every grasp instance [begin, end] into --steps time steps, splats the usable gaze samples "
                 "of each step as Gaussians (unit mass per instance and step), averages over instances and draws each "
                 "grasp as a mosaic PNG: the mean video frame in grey with the gaze density in green. Raw densities go "
                 "to heatmaps.h5.",
                 "handpose-analyze heatmaps recordings/ --out reports/heatmaps",
                 [](CLI::App& app) {
                   app.add_option("dir", heat.dir, "Recording folder or a folder of them")->required()->check(cli::ExistingPath());
                   app.add_option("--out", heat.out, "Output folder")->required();
                   app.add_option("--steps", heat.steps, "Time steps per grasp")->capture_default_str();
                   app.add_option("--tile-width", heat.tile_width, "Tile width (px)")->capture_default_str();
                   app.add_option("--columns", heat.columns, "Tiles per mosaic row")->capture_default_str();
                   app.add_option("--sigma", heat.sigma_px, "Gaussian sigma at tile resolution (px)")->capture_default_str();
                   app.add_option("--min-confidence", heat.min_confidence, "Gaze confidence threshold")->capture_default_str();
                   app.add_option("--gaze-outside", heat.gaze_outside, "Gaze outside the image: error|keep|clamp|invalidate")->capture_default_str();
                   app.add_flag("!--no-frames", heat.frames, "Do not average the video frames (grey background)");
                 },
                 [](RunContext& ctx) {
                   handpose::cli::CheckOutputFolder(heat.out);
                   RunHeatmaps(heat, ctx);
                 }});
  out.push_back({"prepare", "Preprocess grasp recordings into a handpose.grasp_samples file (thesis §6.5).",
                 "Per video frame: the label (grasp id inside [begin, end], 0 = idle), gaze resampled to the frame "
                 "(confidence below --min-confidence dropped) relative to the target box's upper-left corner (px), the "
                 "frame resized to --image-size (uint8 RGB; mean subtraction is the network's job) and, with "
                 "--segmenter, a hand crop around the segmentation centroid. Boxes come from the recording's box file "
                 "or a Darknet detector.",
                 "handpose-analyze prepare recordings/ --out data/samples.h5 --image-size 224 --segmenter seg.yml",
                 [](CLI::App& app) {
                   app.add_option("dir", prep.dir, "Recording folder or a folder of them")->required()->check(cli::ExistingPath());
                   app.add_option("--out", prep.out, "Output samples.h5")->required();
                   app.add_option("--image-size", prep.image_size, "Frame size for the backbone (224 for VGG)")->capture_default_str();
                   app.add_option("--crop-size", prep.crop_size, "Hand crop size (0 = image size)")->capture_default_str();
                   app.add_option("--crop-fraction", prep.crop_fraction, "Crop side / min(frame w, h)")->capture_default_str();
                   app.add_option("--segmenter", prep.segmenter, "Hand segmenter model (train-segmenter)")->check(cli::ExistingPath());
                   app.add_option("--min-confidence", prep.min_confidence, "Gaze confidence threshold")->capture_default_str();
                   app.add_option("--resampling", prep.resampling, "Gaze to frames: mean or nearest")->capture_default_str();
                   app.add_option("--box-hold", prep.box_hold, "Reuse the last box this many frames")->capture_default_str();
                   app.add_option("--gaze-outside", prep.gaze_outside, "Gaze outside the image: error|keep|clamp|invalidate")->capture_default_str();
                   app.add_option("--max-gaze-overrun", prep.max_overrun_s, "Gaze past the video end tolerated (s)")->capture_default_str();
                   app.add_option("--detector-cfg", prep.detector_cfg, "Darknet cfg (with --detector-weights)")->check(cli::ExistingPath());
                   app.add_option("--detector-weights", prep.detector_weights, "Darknet weights")->check(cli::ExistingPath());
                   app.add_option("--detector-class", prep.detector_class, "Class id of the target object")->capture_default_str();
                   app.add_flag("--no-images", prep.no_images, "Gaze and labels only");
                 },
                 [](RunContext& ctx) {
                   handpose::cli::CheckOutputFile(prep.out);
                   RunPrepare(prep, ctx);
                 }});
  out.push_back({"prepare-vr", "VR samples from a Leap recording and a 3-D gaze CSV (thesis §7.2).",
                 "Rows on a uniform --fps grid from the first Leap frame with the 24-D hand vector (wrist, palm, palm + "
                 "normal, fingertips; mm) and the nearest usable 3-D gaze point; rows missing either are left out.",
                 "handpose-analyze prepare-vr recordings/V1_VO1 --out vr.h5",
                 [](CLI::App& app) {
                   app.add_option("recording", vr.recording, "VR recording descriptor (recording.toml) or its folder")
                       ->check(cli::ExistingPath());
                   app.add_option("--leap", vr.leap, "Leap JSON (overrides the descriptor's)")->check(cli::ExistingPath());
                   app.add_option("--gaze3d", vr.gaze3d, "3-D gaze CSV (time_s,x_mm,y_mm,z_mm[,confidence])")->check(cli::ExistingPath());
                   app.add_option("--annotations", vr.annotations, "Grasp annotations")->check(cli::ExistingPath());
                   app.add_option("--out", vr.out, "Output samples.h5")->required();
                   app.add_option("--trial", vr.trial, "Trial name");
                   app.add_option("--subject", vr.subject, "Subject name");
                   app.add_option("--object", vr.object, "Object name");
                   app.add_option("--classes", vr.classes, "Grasp class names (default thesis fig. 6.2)");
                   app.add_option("--fps", vr.fps, "Row rate")->capture_default_str();
                   app.add_option("--min-confidence", vr.min_confidence, "Gaze confidence threshold")->capture_default_str();
                   app.add_option("--normal-offset", vr.normal_offset_mm, "Palm normal offset (mm)")->capture_default_str();
                 },
                 [](RunContext& ctx) {
                   handpose::cli::CheckOutputFile(vr.out);
                   RunPrepareVr(vr, ctx);
                 }});
  out.push_back({"train-segmenter", "Train the per-pixel hand segmenter from labelled masks.",
                 "Takes --frames evenly spaced frames of every recording under DIR whose descriptor names hand_masks "
                 "(the simulator's truth masks or a user's), trains a random forest on Lab/HSV and local-mean colour "
                 "features and writes an OpenCV YAML model for prepare --segmenter.",
                 "handpose-analyze train-segmenter recordings/ --out models/hand_seg.yml",
                 [](CLI::App& app) {
                   app.add_option("dir", seg.dir, "Recording folder or a folder of them")->required()->check(cli::ExistingPath());
                   app.add_option("--out", seg.out, "Output model (.yml)")->required();
                   app.add_option("--truth", seg.truth, "handpose-synth truth folder (default DIR/truth when present)");
                   app.add_option("--frames", seg.frames, "Training frames per recording")->capture_default_str();
                   app.add_option("--trees", seg.trees, "Trees")->capture_default_str();
                   app.add_option("--depth", seg.depth, "Tree depth")->capture_default_str();
                   app.add_option("--work-width", seg.work_width, "Classification width (px)")->capture_default_str();
                 },
                 [](RunContext& ctx) {
                   handpose::cli::CheckOutputFile(seg.out);
                   RunTrainSegmenter(seg, ctx);
                 }});
  return out;
}

}  // namespace handpose::analyze
