// handpose-export: trained models -> files an application can load without the training
// stack: the runtime format (lib/runtime, docs/runtime-format.md), ONNX, TorchScript.
#include <filesystem>

#include <nlohmann/json.hpp>

#include "handpose/cli/app.hpp"
#include "handpose/core/atomic_file.hpp"
#include "handpose/core/error.hpp"
#include "handpose/core/logging.hpp"
#include "handpose/estimation/model_file.hpp"
#include "handpose/estimation/session_file.hpp"
#include "handpose/export/estimation_export.hpp"
#include "handpose/export/grasp_export.hpp"
#include "handpose/export/image_export.hpp"
#include "handpose/export/onnx_export.hpp"
#include "handpose/prediction/weights.hpp"

namespace {

struct ExportConfig {
  std::string model, format = "runtime", out, device, test_session, checkpoint = "best", grasp_templates;
  int pca_components = 0;
  double pca_variance = 0.0;
};

// A handpose-train model folder (gaze and VR networks).
void RunGrasp(const ExportConfig& c, handpose::cli::RunContext& ctx) {
  using namespace handpose;
  if (!c.device.empty() || !c.test_session.empty() || c.pca_components > 0 || c.pca_variance > 0)
    throw UsageError("--device, --test-session and --pca-* apply to estimation models, not to " + c.model);
  const prediction::TrainedModel trained = prediction::LoadTrainedModel(c.model, c.checkpoint);
  if (prediction::UsesImages(trained.config().kind)) {
    if (c.format != "onnx" || !c.grasp_templates.empty())
      throw UsageError(fmt::format("{}: network {} (image branch) exports as --format onnx only, without --grasp-templates",
                                   c.model, prediction::NetworkName(trained.config().kind)));
    const exporter::ImageNetworkWeights weights = exporter::ReadImageNetwork(c.model, c.checkpoint);
    const exporter::OnnxReport report = exporter::WriteOnnxImageNetwork(weights, c.out);
    auto& j = ctx.summary();
    j["model_kind"] = "grasp_prediction";
    j["network"] = prediction::NetworkName(weights.kind);
    j["class_names"] = weights.class_names;
    j["backbone"] = weights.backbone;
    j["image_size"] = weights.image_size;
    j["onnx"] = {{"opset", report.opset}, {"ir_version", report.ir_version}};
    j["bytes"] = report.bytes;
    LogInfo("{}: {} network ({} backbone), {} classes, {} bytes (onnx)", c.out, prediction::NetworkName(weights.kind),
            weights.backbone, weights.class_names.size(), report.bytes);
    ctx.AddOutput("onnx", c.out);
    return;
  }
  const prediction::SequenceNetworkWeights weights = prediction::ExtractSequenceWeights(trained);
  auto& j = ctx.summary();
  j["model_kind"] = "grasp_prediction";
  j["network"] = prediction::NetworkName(weights.kind);
  j["class_names"] = weights.class_names;
  j["sequence_length"] = weights.sequence_length;
  if (!c.grasp_templates.empty() && c.format != "runtime")
    throw UsageError("--grasp-templates: only the runtime format holds grasp pose templates");
  std::int64_t bytes = 0;
  if (c.format == "runtime") {
    Provenance provenance = ctx.MakeProvenance();
    provenance.AddInput(std::filesystem::path(c.model) / "model.json");
    provenance.AddInput(std::filesystem::path(c.model) / (c.checkpoint + ".pt"));
    exporter::GraspTemplates templates;
    if (!c.grasp_templates.empty()) {
      templates = exporter::ReadGraspTemplates(c.grasp_templates, weights.class_names);
      provenance.AddInput(c.grasp_templates);
    }
    const auto data = exporter::ToRuntimeGrasp(weights, provenance, c.grasp_templates.empty() ? nullptr : &templates);
    const std::vector<unsigned char> file = runtime::Serialize(data.ToFile());
    WriteFileAtomic(c.out, std::string(file.begin(), file.end()));
    bytes = static_cast<std::int64_t>(file.size());
    j["templates"] = !c.grasp_templates.empty();
  } else if (c.format == "onnx") {
    const exporter::OnnxReport report = exporter::WriteOnnxGrasp(weights, c.out);
    j["onnx"] = {{"opset", report.opset}, {"ir_version", report.ir_version}};
    bytes = report.bytes;
  } else {
    bytes = exporter::WriteTorchScriptGrasp(weights, c.out);
  }
  j["bytes"] = bytes;
  LogInfo("{}: {} network, {} classes, {} bytes ({})", c.out, prediction::NetworkName(weights.kind),
          weights.class_names.size(), bytes, c.format);
  ctx.AddOutput(c.format, c.out);
}

void Run(const ExportConfig& c, handpose::cli::RunContext& ctx) {
  using namespace handpose;
  if (std::filesystem::is_directory(c.model)) return RunGrasp(c, ctx);
  if (!c.grasp_templates.empty()) throw UsageError("--grasp-templates applies to grasp-prediction model folders");
  const estimation::EstimationModel model = estimation::ReadEstimationModel(c.model);
  auto& j = ctx.summary();
  j["model_kind"] = "estimation";
  j["encoding"] = std::string(estimation::EncodingName(model.encoder.encoding()));
  if (c.format == "onnx") {
    const exporter::OnnxReport report = exporter::WriteOnnxEncoder(model, c.out);
    j["onnx"] = {{"opset", report.opset}, {"ir_version", report.ir_version}, {"bytes", report.bytes}};
    ctx.AddOutput("onnx", c.out);
    return;
  }
  if (c.format != "runtime")
    throw UsageError("--format " + c.format + ": estimation models export as runtime or onnx");
  io::DeviceGeometry device = io::DeviceGeometry::IPad2();
  if (!c.device.empty()) device = io::ParseDeviceGeometry(ReadFile(c.device), "device", c.device);
  exporter::ReductionOptions reduction{c.pca_components, c.pca_variance};
  if (const std::string why = reduction.Validate(); !why.empty()) throw UsageError(why);
  Provenance provenance = ctx.MakeProvenance();
  provenance.AddInput(c.model);
  const runtime::EstimationModelData data = exporter::ToRuntimeEstimation(model, device, reduction, provenance);
  const std::vector<unsigned char> bytes = runtime::Serialize(data.ToFile());
  WriteFileAtomic(c.out, std::string(bytes.begin(), bytes.end()));
  j["runtime_bytes"] = bytes.size();
  j["database_poses"] = data.database.cols();
  j["database_dims"] = data.database.rows();
  j["explained_variance"] = data.explained_variance;
  LogInfo("{}: {} bytes, {} poses x {} dims{}", c.out, bytes.size(), data.database.cols(), data.database.rows(),
          data.basis.size() ? fmt::format(" (PCA, {:.4f} of the variance)", data.explained_variance) : "");
  if (!c.test_session.empty()) {
    const estimation::TrainingSet test = estimation::ReadSession(c.test_session);
    const runtime::EstimationModelData full = exporter::ToRuntimeEstimation(model, device, {}, provenance);
    const exporter::LabellingComparison cmp = exporter::CompareLabelling(full, data, test);
    j["labelling"] = {{"frames", cmp.frames},
                      {"accuracy_full", cmp.accuracy_full},
                      {"accuracy_exported", cmp.accuracy_reduced},
                      {"accuracy_full_every_frame", cmp.accuracy_full_every_frame},
                      {"accuracy_exported_every_frame", cmp.accuracy_reduced_every_frame},
                      {"joint_angle_deg_full", cmp.joint_angle_deg_full},
                      {"joint_angle_deg_exported", cmp.joint_angle_deg_reduced}};
    LogInfo("labelling accuracy on {} ({} frames): full {:.4f}, exported {:.4f} (streaming); every frame {:.4f} / {:.4f}",
            c.test_session, cmp.frames, cmp.accuracy_full, cmp.accuracy_reduced, cmp.accuracy_full_every_frame,
            cmp.accuracy_reduced_every_frame);
  }
  ctx.AddOutput("runtime", c.out);
}

}  // namespace

int main(int argc, char** argv) {
  static ExportConfig config;
  handpose::cli::CommandSpec spec{
      "handpose-export", "Export a trained model for applications (runtime file, ONNX).",
      "Reads a handpose.estimation_model file (handpose-fit) or a handpose-train model folder (gaze and VR "
      "networks) and writes it for use without the training stack: "
      "--format runtime writes the self-contained, checksummed file read by libhandpose_runtime "
      "(docs/runtime-format.md): coefficients, input conventions, the touch device and the labelling pose "
      "database, optionally PCA-reduced (--pca-components / --pca-variance; --test-session reports the labelling "
      "accuracy of the full and the exported database); for a network: the LSTM and dense weights, preprocessing, "
      "class names and optional grasp pose templates (--grasp-templates). --format onnx writes the encoder or the "
      "network as an ONNX graph (hand-image and combined networks: ONNX only, backbone included), --format torchscript a network as a TorchScript module.",
      "handpose-export --model models/quadratic.h5 --format runtime --out quadratic.hprt",
      [](CLI::App& app) {
        app.add_option("--model", config.model, "Trained model: a handpose.estimation_model file or a handpose-train folder")
            ->required()
            ->check(handpose::cli::ExistingPath());
        app.add_option("--format", config.format, "runtime | onnx | torchscript (networks only)")
            ->capture_default_str()
            ->check(CLI::IsMember({"runtime", "onnx", "torchscript"}));
        app.add_option("--out", config.out, "Output file")->required();
        app.add_option("--device", config.device, "Touch device geometry TOML ([device] table); default iPad 2")
            ->check(handpose::cli::ExistingPath());
        app.add_option("--checkpoint", config.checkpoint, "Model folders: best | last")
            ->capture_default_str()
            ->check(CLI::IsMember({"best", "last"}));
        app.add_option("--grasp-templates", config.grasp_templates,
                       "Model folders, runtime format: TOML with one hand pose per class (docs/runtime-format.md)")
            ->check(handpose::cli::ExistingPath());
        app.add_option("--pca-components", config.pca_components, "Reduce the labelling database to N PCA components");
        app.add_option("--pca-variance", config.pca_variance,
                       "Reduce the labelling database to the fewest components explaining this fraction");
        app.add_option("--test-session", config.test_session,
                       "handpose.session: report labelling accuracy of the full vs the exported database")
            ->check(handpose::cli::ExistingPath());
      },
      [](handpose::cli::RunContext& ctx) {
        handpose::cli::CheckOutputFile(config.out);
        Run(config, ctx);
      }};
  return handpose::cli::AppMain(argc, argv, spec);
}
