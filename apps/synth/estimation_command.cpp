#include "estimation_command.hpp"

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "handpose/core/error.hpp"
#include "handpose/core/threads.hpp"
#include "handpose/synth/estimation.hpp"

namespace handpose::apps {
namespace {

struct EstimationCommandOptions {
  std::string out;
  double scale = 1.0;
  std::optional<double> offset_s;
  std::string mocap_format = "c3d";
  std::string touch_format = "tuio";
  std::vector<std::string> sessions = {"train", "test"};
  std::string hand_model;
};

bool IsPath(const std::string& s) {
  return s.find('/') != std::string::npos || (s.size() > 5 && s.compare(s.size() - 5, 5, ".toml") == 0);
}

void RunEstimationCommand(const EstimationCommandOptions& o, cli::RunContext& ctx) {
  synth::EstimationOptions options;
  options.seed = ctx.common().seed;
  options.scale = o.scale;
  options.offset_s = o.offset_s;
  options.mocap_format = synth::ParseMocapFormat(o.mocap_format);
  options.touch_format = synth::ParseTouchFormat(o.touch_format);
  options.sessions = o.sessions;
  options.threads = std::max(1, ctx.common().threads);
  if (!o.hand_model.empty()) {
    if (IsPath(o.hand_model)) {
      options.hand_model = o.hand_model;
    } else {  // a name in configs/hand/
      options.hand_model = synth::DefaultHandModelPath().parent_path() / (o.hand_model + ".toml");
      options.hand_model_name = o.hand_model;
    }
  }
  const synth::EstimationResult result = synth::SimulateEstimation(options, o.out, ctx.MakeProvenance());
  nlohmann::json sessions = nlohmann::json::object();
  for (const synth::SessionSummary& s : result.sessions) {
    nlohmann::json files = nlohmann::json::array();
    for (const auto& f : s.files) files.push_back(f.string());
    sessions[s.name] = {{"mocap_frames", s.mocap_frames},   {"touch_frames", s.touch_frames},
                        {"contact_frames", s.contact_frames}, {"protocol_frames", s.protocol_frames},
                        {"offset_s", s.offset_s},           {"drift_ppm", s.drift_ppm},
                        {"duration_s", s.duration_s},       {"solves", s.solves},
                        {"max_contact_error_mm", s.max_contact_error_mm}, {"files", files}};
    ctx.AddOutput(s.name, (std::filesystem::path(o.out) / s.name / "session.toml").string());
    ctx.AddOutput(s.name + "_truth", (std::filesystem::path(o.out) / "truth" / (s.name + ".h5")).string());
  }
  ctx.summary()["sessions"] = sessions;
  ctx.summary()["scale"] = o.scale;
  ctx.summary()["wall_s"] = result.wall_s;
}

}  // namespace

cli::CommandSpec EstimationCommand() {
  auto options = std::make_shared<EstimationCommandOptions>();
  cli::CommandSpec spec;
  spec.name = "estimation";
  spec.summary = "Simulate the estimation experiment's Vicon + iPad sessions (train, test) with ground truth.";
  spec.description =
      "Writes OUT/train/ and OUT/test/ exactly like recorded sessions (session.toml, C3D and/or Vicon CSV "
      "with 23 markers and joint-angle model outputs at 120 Hz, a ~60 Hz TUIO or CSV touch log on its own "
      "drifting clock) and the ground truth OUT/truth/<session>.h5 (clock offset and drift, tablet pose, "
      "true finger of every touch, true poses). The model is docs/synth-estimation.md.";
  spec.example = "handpose-synth estimation --out data/synth --scale 0.25 --seed 7 --json";
  spec.add_options = [options](CLI::App& app) {
    app.add_option("--out", options->out, "Output folder")->required();
    app.add_option("--scale", options->scale, "Fraction of the protocol's frames, (0, 4]")
        ->capture_default_str()
        ->check(CLI::Range(1e-6, 4.0));
    app.add_option("--offset", options->offset_s, "Clock offset in seconds (touch -> mocap); random when unset");
    app.add_option("--mocap-format", options->mocap_format, "c3d | csv | both")
        ->capture_default_str()
        ->check(CLI::IsMember({"c3d", "csv", "both"}));
    app.add_option("--touch-format", options->touch_format, "tuio | csv")
        ->capture_default_str()
        ->check(CLI::IsMember({"tuio", "csv"}));
    app.add_option("--sessions", options->sessions, "Which sessions: train and/or test")
        ->capture_default_str()
        ->check(CLI::IsMember({"train", "test"}));
    app.add_option("--hand-model", options->hand_model,
                   "Skeleton: a name in configs/hand/ or a TOML path (default default-48dof)");
  };
  spec.run = [options](cli::RunContext& ctx) {
    cli::CheckOutputFolder(options->out);
    RunEstimationCommand(*options, ctx);
  };
  return spec;
}

}  // namespace handpose::apps
