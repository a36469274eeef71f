#include "grasp_command.hpp"

#include <memory>
#include <string>

#include "handpose/synth/grasp.hpp"

namespace handpose::apps {
namespace {

struct GraspCommandOptions {
  std::string experiment;
  std::string out;
  double scale = 1.0;
  std::string params;
  std::string hand_model;
  int width = 0, height = 0;
  bool no_video = false;
};

void RunGraspCommand(const GraspCommandOptions& o, cli::RunContext& ctx) {
  synth::GraspOptions options;
  options.experiment = synth::ParseGraspExperiment(o.experiment);
  options.seed = ctx.common().seed;
  options.scale = o.scale;
  options.params = o.params;
  options.hand_model = o.hand_model;
  options.frame_width_px = o.width;
  options.frame_height_px = o.height;
  options.video = !o.no_video;
  const synth::GraspResult r = synth::SimulateGrasp(options, o.out, ctx.MakeProvenance());
  nlohmann::json recs = nlohmann::json::array();
  for (const auto& s : r.recordings) {
    recs.push_back({{"name", s.name}, {"subject", s.subject}, {"objects", s.objects}, {"trials", s.trials},
                    {"frames", s.frames}, {"gaze_samples", s.gaze_samples}, {"bytes", s.bytes}});
  }
  nlohmann::json per_class = nlohmann::json::object();
  for (std::size_t c = 0; c < r.class_names.size(); ++c) per_class[r.class_names[c]] = r.class_frames[c];
  ctx.summary()["experiment"] = r.experiment;
  ctx.summary()["scale"] = o.scale;
  ctx.summary()["frames"] = r.frames;
  ctx.summary()["class_frames"] = per_class;
  ctx.summary()["recordings"] = recs;
  ctx.summary()["bytes"] = r.bytes;
  ctx.summary()["gaze_lead_mean_s"] = r.gaze_lead_mean_s;
  ctx.summary()["wall_s"] = r.wall_s;
  ctx.AddOutput("experiment", (std::filesystem::path(o.out) / "experiment.toml").string());
  ctx.AddOutput("truth", (std::filesystem::path(o.out) / "truth").string());
}

}  // namespace

cli::CommandSpec GraspCommand() {
  auto options = std::make_shared<GraspCommandOptions>();
  cli::CommandSpec spec;
  spec.name = "grasp";
  spec.summary = "Simulate the grasp-prediction experiments (bottles, stick, tasks, vr) with ground truth.";
  spec.description =
      "Writes OUT/<recording>/ exactly like a recorded session (recording.toml; egocentric MJPG video at 24 fps, "
      "a Pupil Player gaze export at 60 Hz, annotation and per-frame object-box CSVs; VR: Leap playback JSON at "
      "30 fps, 3-D gaze CSV, object positions), OUT/experiment.toml listing them, and the ground truth "
      "OUT/truth/<recording>.h5 (gaze targets and lead times, hand masks and poses). Behaviour parameters: "
      "configs/synth/grasp-<experiment>.toml (--params); model: docs/synth-grasp.md; formats: docs/grasp-recordings.md.";
  spec.example = "handpose-synth grasp --experiment bottles --out data/synth-bottles --scale 0.1 --seed 7 --json";
  spec.add_options = [options](CLI::App& app) {
    app.add_option("--experiment", options->experiment, "bottles | stick | tasks | vr")
        ->required()
        ->check(CLI::IsMember({"bottles", "stick", "tasks", "vr"}));
    app.add_option("--out", options->out, "Output folder (one experiment)")->required();
    app.add_option("--scale", options->scale, "Fraction of the protocol's grasp sets (tasks: tasks), (0, 4]")
        ->capture_default_str()
        ->check(CLI::Range(1e-6, 4.0));
    app.add_option("--params", options->params,
                   "Behaviour/scene parameter TOML (default configs/synth/grasp-<experiment>.toml)")
        ->check(CLI::ExistingFile);
    app.add_option("--hand-model", options->hand_model, "Skeleton TOML (default configs/hand/default-48dof.toml)")
        ->check(CLI::ExistingFile);
    app.add_option("--width", options->width, "Video width in px (default: the parameter file's)")->check(CLI::Range(16, 4096));
    app.add_option("--height", options->height, "Video height in px")->check(CLI::Range(16, 4096));
    app.add_flag("--no-video", options->no_video, "Skip rendering the video (everything else is written)");
  };
  spec.run = [options](cli::RunContext& ctx) {
    cli::CheckOutputFolder(options->out);
    RunGraspCommand(*options, ctx);
  };
  return spec;
}

}  // namespace handpose::apps
