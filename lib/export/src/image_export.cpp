// Hand-image and combined networks -> ONNX (image_export.hpp). Weights come from the model
// folder's libtorch archives (nested per submodule, as torch::save writes them) after
// LoadTrainedModel has validated the folder (shapes, backbone checksum).
#include "handpose/export/image_export.hpp"

#include <fmt/format.h>
#include <fmt/ranges.h>
#include <nlohmann/json.hpp>
#include <torch/script.h>
#include <torch/torch.h>

#include "handpose/core/atomic_file.hpp"
#include "handpose/core/error.hpp"
#include "handpose/core/provenance.hpp"
#include "handpose/prediction/train.hpp"
#include "onnx_graph.hpp"

namespace handpose::exporter {

namespace fs = std::filesystem;
using namespace onnx_graph;

namespace {

BackboneLayer Layer(BackboneLayer::Kind kind, std::string path) {
  BackboneLayer l;
  l.kind = kind;
  l.path = std::move(path);
  return l;
}

std::vector<float> Floats(const torch::Tensor& t) {
  const auto c = t.detach().to(torch::kFloat32).contiguous();
  return {c.data_ptr<float>(), c.data_ptr<float>() + c.numel()};
}

torch::Tensor Read(torch::serialize::InputArchive& a, const std::string& key, const std::string& file,
                   const std::string& where) {
  torch::Tensor t;
  if (!a.try_read(key, t)) throw InputError::At(file, where + key, "a tensor " + key, "nothing");
  return t;
}

torch::serialize::InputArchive Child(torch::serialize::InputArchive& a, const std::string& key, const std::string& file) {
  torch::serialize::InputArchive child;
  try {
    a.read(key, child);
  } catch (const c10::Error&) {
    throw InputError::At(file, key, "the submodule " + key, "nothing");
  }
  return child;
}

// The small CNN of lib/prediction: body.{3i} = Conv2d 3x3 padding 1, then ReLU, MaxPool 2.
std::vector<BackboneLayer> SmallCnnLayers(torch::serialize::InputArchive& cnn, const std::vector<int>& channels,
                                          const std::string& file, const std::string& prefix) {
  auto body = Child(cnn, "body", file);
  std::vector<BackboneLayer> layers;
  int in = 3;
  for (std::size_t i = 0; i < channels.size(); ++i) {
    auto conv = Child(body, std::to_string(3 * i), file);
    BackboneLayer c;
    c.kind = BackboneLayer::Kind::kConv;
    c.path = fmt::format("{}body.{}", prefix, 3 * i);
    const torch::Tensor w = Read(conv, "weight", file, c.path + ".");
    if (w.dim() != 4 || w.size(0) != channels[i] || w.size(1) != in || w.size(2) != 3 || w.size(3) != 3)
      throw InputError::At(file, c.path + ".weight", fmt::format("({}, {}, 3, 3)", channels[i], in),
                           fmt::format("({})", fmt::join(w.sizes(), ", ")));
    c.in = in;
    c.out = channels[i];
    c.kernel = {3, 3};
    c.padding = {1, 1};
    c.weight = Floats(w);
    c.bias = Floats(Read(conv, "bias", file, c.path + "."));
    layers.push_back(std::move(c));
    layers.push_back(Layer(BackboneLayer::Kind::kRelu, fmt::format("{}body.{}", prefix, 3 * i + 1)));
    BackboneLayer pool = Layer(BackboneLayer::Kind::kMaxPool, fmt::format("{}body.{}", prefix, 3 * i + 2));
    pool.kernel = pool.stride = {2, 2};
    layers.push_back(std::move(pool));
    in = channels[i];
  }
  return layers;
}

// The mapped stack in libtorch (the reference the mapping is checked with, and the shapes).
torch::Tensor ApplyLayers(const std::vector<BackboneLayer>& layers, torch::Tensor x) {
  for (const BackboneLayer& l : layers) {
    switch (l.kind) {
      case BackboneLayer::Kind::kConv: {
        const auto w = torch::from_blob(const_cast<float*>(l.weight.data()), {l.out, l.in, l.kernel[0], l.kernel[1]});
        const auto b = torch::from_blob(const_cast<float*>(l.bias.data()), {l.out});
        x = torch::conv2d(x, w, b, {l.stride[0], l.stride[1]}, {l.padding[0], l.padding[1]},
                          {l.dilation[0], l.dilation[1]});
        break;
      }
      case BackboneLayer::Kind::kRelu: x = torch::relu(x); break;
      case BackboneLayer::Kind::kMaxPool:
        x = torch::max_pool2d(x, {l.kernel[0], l.kernel[1]}, {l.stride[0], l.stride[1]}, {l.padding[0], l.padding[1]},
                              {l.dilation[0], l.dilation[1]}, l.ceil_mode);
        break;
      case BackboneLayer::Kind::kFlatten: x = x.flatten(1); break;
    }
  }
  return x.flatten(1);
}

std::array<std::int64_t, 2> Pair(const torch::jit::IValue& v, const std::string& file, const std::string& what) {
  if (v.isInt()) return {v.toInt(), v.toInt()};
  std::vector<std::int64_t> xs;
  if (v.isIntList()) {
    xs = v.toIntVector();
  } else if (v.isTuple()) {
    for (const auto& e : v.toTupleRef().elements()) {
      if (!e.isInt()) throw InputError::At(file, what, "an int or a pair of ints", e.tagKind());
      xs.push_back(e.toInt());
    }
  } else {
    throw InputError::At(file, what, "an int or a pair of ints", v.tagKind());
  }
  if (xs.size() != 2) throw InputError::At(file, what, "a pair of ints", fmt::format("{} values", xs.size()));
  return {xs[0], xs[1]};
}

torch::jit::IValue Attr(const torch::jit::Module& m, const std::string& name, const std::string& file,
                        const std::string& path) {
  if (!m.hasattr(name))
    throw InputError::At(file, path + "." + name,
                         "the module attribute " + name + " (a scripted module: torch.jit.script; traced modules drop it)",
                         "nothing");
  return m.attr(name);
}

void MapModule(const torch::jit::Module& m, const std::string& path, const std::string& file,
               std::vector<BackboneLayer>* out) {
  const std::string type = m.type()->name() ? m.type()->name()->qualifiedName() : std::string("<anonymous>");
  const std::string name = type.substr(type.rfind('.') + 1);
  const auto where = [&](const std::string& attr) { return (path.empty() ? "" : path + ".") + attr; };
  if (name == "Conv2d") {
    BackboneLayer c;
    c.kind = BackboneLayer::Kind::kConv;
    c.path = path;
    const torch::Tensor w = Attr(m, "weight", file, path).toTensor();
    const auto groups = Attr(m, "groups", file, path).toInt();
    if (groups != 1) throw InputError::At(file, where("groups"), "1 (grouped convolutions are not exported)", std::to_string(groups));
    const auto pad = Attr(m, "padding", file, path);
    if (pad.isString()) throw InputError::At(file, where("padding"), "explicit padding", "'" + pad.toStringRef() + "'");
    const auto mode = Attr(m, "padding_mode", file, path);
    if (!mode.isString() || mode.toStringRef() != "zeros")
      throw InputError::At(file, where("padding_mode"), "zeros", mode.isString() ? mode.toStringRef() : mode.tagKind());
    c.out = static_cast<int>(w.size(0));
    c.in = static_cast<int>(w.size(1));
    c.kernel = {w.size(2), w.size(3)};
    c.stride = Pair(Attr(m, "stride", file, path), file, where("stride"));
    c.padding = Pair(pad, file, where("padding"));
    c.dilation = Pair(Attr(m, "dilation", file, path), file, where("dilation"));
    c.weight = Floats(w);
    const auto bias = Attr(m, "bias", file, path);
    c.bias = bias.isTensor() ? Floats(bias.toTensor()) : std::vector<float>(static_cast<std::size_t>(c.out), 0.0f);
    out->push_back(std::move(c));
  } else if (name == "ReLU") {
    out->push_back(Layer(BackboneLayer::Kind::kRelu, path));
  } else if (name == "MaxPool2d") {
    BackboneLayer p = Layer(BackboneLayer::Kind::kMaxPool, path);
    p.kernel = Pair(Attr(m, "kernel_size", file, path), file, where("kernel_size"));
    const auto stride = Attr(m, "stride", file, path);
    p.stride = stride.isNone() ? p.kernel : Pair(stride, file, where("stride"));
    p.padding = Pair(Attr(m, "padding", file, path), file, where("padding"));
    p.dilation = Pair(Attr(m, "dilation", file, path), file, where("dilation"));
    p.ceil_mode = Attr(m, "ceil_mode", file, path).toBool();
    if (Attr(m, "return_indices", file, path).toBool())
      throw InputError::At(file, where("return_indices"), "False", "True");
    out->push_back(std::move(p));
  } else if (name == "Flatten") {
    if (Attr(m, "start_dim", file, path).toInt() != 1 || Attr(m, "end_dim", file, path).toInt() != -1)
      throw InputError::At(file, path, "Flatten(start_dim=1, end_dim=-1)", "other dimensions");
    out->push_back(Layer(BackboneLayer::Kind::kFlatten, path));
  } else if (name == "Dropout" || name == "Identity") {
    // Identity at inference.
  } else {
    // A container: its children in registration order (MapTorchScriptBackbone checks that
    // this is what its forward computes).
    const auto children = m.named_children();
    if (children.size() == 0)
      throw Error(fmt::format("{}: cannot export the TorchScript backbone: module '{}' is a {} ({}); supported are "
                              "stacks of Conv2d, ReLU, MaxPool2d, Flatten, Dropout and Identity modules",
                              file, path.empty() ? "<root>" : path, name, type));
    for (const auto& child : children) MapModule(child.value, where(child.name), file, out);
  }
}

std::vector<float> ToFloats(const nlohmann::json& j) { return j.get<std::vector<float>>(); }

}  // namespace

std::vector<BackboneLayer> MapTorchScriptBackbone(const fs::path& file, int image_size) {
  torch::jit::Module module;
  try {
    module = torch::jit::load(file.string());
  } catch (const c10::Error& e) {
    const std::string what = e.what_without_backtrace();
    throw InputError::At(file.string(), "", "a TorchScript module", what.substr(0, what.find('\n')));
  }
  module.eval();
  std::vector<BackboneLayer> layers;
  MapModule(module, "", file.string(), &layers);
  // The mapping assumed forward = the modules in registration order: check it.
  torch::NoGradGuard no_grad;
  torch::manual_seed(7);
  const torch::Tensor probe = torch::randn({2, 3, image_size, image_size}) * 50.0;
  torch::Tensor want;
  try {
    want = module.forward({probe}).toTensor().flatten(1);
  } catch (const c10::Error& e) {
    const std::string what = e.what_without_backtrace();
    throw InputError::At(file.string(), "forward", fmt::format("a module taking 2 x 3 x {0} x {0} images", image_size),
                         what.substr(0, what.find('\n')));
  }
  torch::Tensor got;
  try {
    got = ApplyLayers(layers, probe);
  } catch (const c10::Error&) {
  }
  std::vector<std::string> found;
  for (const auto& l : layers) found.push_back(l.path);
  if (!got.defined() || got.sizes() != want.sizes() ||
      (got - want).abs().max().item<double>() > 1e-4 * (1.0 + want.abs().max().item<double>()))
    throw Error(fmt::format("{}: cannot export the TorchScript backbone: its forward is not the sequence of its modules "
                            "({}); only plain layer stacks such as nn.Sequential map to ONNX",
                            file.string(), found.empty() ? std::string("none") : fmt::format("{}", fmt::join(found, ", "))));
  return layers;
}

ImageNetworkWeights ReadImageNetwork(const fs::path& dir, const std::string& checkpoint) {
  // Validates the folder: the checkpoint loads into the network model.json describes and the
  // backbone file is the one the network was trained with.
  const prediction::TrainedModel model = prediction::LoadTrainedModel(dir, checkpoint);
  const prediction::NetworkConfig& config = model.config();
  if (!prediction::UsesImages(config.kind))
    throw UsageError(fmt::format("{}: network {} has no image branch", dir.string(), prediction::NetworkName(config.kind)));
  const std::string meta_file = (dir / "model.json").string();
  const auto meta = nlohmann::json::parse(ReadFile(dir / "model.json"));
  ImageNetworkWeights w;
  w.kind = config.kind;
  w.class_names = model.class_names();
  w.image_size = config.image_size;
  w.pixel_mean_rgb = config.pixel_mean_rgb;
  w.pixel_scale = config.pixel_scale;
  w.bgr = config.channel_order == "bgr";
  const std::string weights_file = (dir / (checkpoint + ".pt")).string();
  torch::serialize::InputArchive net;
  net.load_from(weights_file);
  const bool scratch = meta.at("dims").at("scratch_backbone").get<bool>();
  if (scratch) {
    auto cnn = Child(net, "backbone", weights_file);
    w.layers = SmallCnnLayers(cnn, config.small_channels, weights_file, "backbone.");
    w.backbone = "small (trained with the network)";
  } else if (config.backbone == "small") {
    const std::string file = (dir / "backbone.pt").string();
    torch::serialize::InputArchive cnn;
    cnn.load_from(file);
    w.layers = SmallCnnLayers(cnn, config.small_channels, file, "");
    w.backbone = "small-pretrained";
  } else {
    w.layers = MapTorchScriptBackbone(config.backbone_weights, config.image_size);
    w.backbone = config.backbone + ":" + fs::path(config.backbone_weights).filename().string();
  }
  {
    torch::NoGradGuard no_grad;
    w.features_per_image = ApplyLayers(w.layers, torch::zeros({1, 3, w.image_size, w.image_size})).size(1);
  }
  if (prediction::UsesSequence(config.kind)) {
    prediction::SequenceNetworkWeights s;
    s.kind = config.kind;
    s.sequence_length = config.sequence_length;
    s.class_names = w.class_names;
    s.channel_names = {"gaze_rel_x_px", "gaze_rel_y_px", "gaze_valid"};
    s.mean = ToFloats(meta.at("preprocessing").at("sequence_mean"));
    s.stddev = ToFloats(meta.at("preprocessing").at("sequence_std"));
    s.valid_channel = 2;
    if (s.mean.size() != 3 || s.stddev.size() != 3)
      throw InputError::At(meta_file, "preprocessing.sequence_mean", "3 gaze channel means and stds",
                           std::to_string(s.mean.size()));
    auto lstm = Child(net, "lstm", weights_file);
    for (int l = 0; l < config.lstm_layers; ++l) {
      prediction::LstmLayerWeights L;
      const std::string where = "lstm.";
      const torch::Tensor w_ih = Read(lstm, fmt::format("weight_ih_l{}", l), weights_file, where);
      L.input = static_cast<int>(w_ih.size(1));
      L.hidden = config.lstm_hidden;
      L.w_ih = Floats(w_ih);
      L.w_hh = Floats(Read(lstm, fmt::format("weight_hh_l{}", l), weights_file, where));
      L.b_ih = Floats(Read(lstm, fmt::format("bias_ih_l{}", l), weights_file, where));
      L.b_hh = Floats(Read(lstm, fmt::format("bias_hh_l{}", l), weights_file, where));
      s.lstm.push_back(std::move(L));
    }
    w.sequence = std::move(s);
  }
  auto head = Child(net, "head", weights_file);
  for (std::size_t i = 0; i <= config.dense.size(); ++i) {
    auto linear = Child(head, std::to_string(2 * i), weights_file);
    const std::string where = fmt::format("head.{}.", 2 * i);
    const torch::Tensor weight = Read(linear, "weight", weights_file, where);
    prediction::DenseLayerWeights d;
    d.output = static_cast<int>(weight.size(0));
    d.input = static_cast<int>(weight.size(1));
    d.weight = Floats(weight);
    d.bias = Floats(Read(linear, "bias", weights_file, where));
    w.head.push_back(std::move(d));
  }
  const std::int64_t head_in = 2 * w.features_per_image + (w.sequence ? config.lstm_hidden : 0);
  if (w.head.empty() || w.head[0].input != head_in)
    throw InputError::At(weights_file, "head.0.weight",
                         fmt::format("{} inputs (2 x {} image features{})", head_in, w.features_per_image,
                                     w.sequence ? fmt::format(" + {} LSTM", config.lstm_hidden) : ""),
                         w.head.empty() ? "no head" : std::to_string(w.head[0].input));
  return w;
}

OnnxReport WriteOnnxImageNetwork(const ImageNetworkWeights& w, const fs::path& path) {
  const int S = w.image_size;
  const int C = static_cast<int>(w.class_names.size());
  onnx::ModelProto m;
  m.set_ir_version(onnx::IR_VERSION);
  m.set_producer_name("handpose-export");
  m.set_producer_version(ToolVersion());
  m.set_doc_string(fmt::format("handpose {} grasp network ({} backbone): frame, crop (N x 3 x {} x {} RGB 0..255){} -> "
                               "likelihoods (N x {}); docs/runtime-format.md",
                               prediction::NetworkName(w.kind), w.backbone, S, S,
                               w.sequence ? ", x (N x T x 3 raw gaze channels), h0, c0" : "", C));
  auto* opset = m.add_opset_import();
  opset->set_domain("");
  opset->set_version(kOnnxOpset);
  std::string classes;
  for (const auto& c : w.class_names) classes += (classes.empty() ? "" : ",") + c;
  const std::pair<std::string, std::string> props[] = {
      {"network", prediction::NetworkName(w.kind)},
      {"class_names", classes},
      {"backbone", w.backbone},
      {"image_size", std::to_string(S)},
      {"image_input", "RGB 0..255 float, N x 3 x S x S, resized bilinearly (align_corners=false) and rounded"},
      {"sequence_length", w.sequence ? std::to_string(w.sequence->sequence_length) : "0"}};
  for (const auto& [k, v] : props) {
    auto* p = m.add_metadata_props();
    p->set_key(k);
    p->set_value(v);
  }
  onnx::GraphProto* g = m.mutable_graph();
  g->set_name("handpose_image_grasp");
  AddValueInfo(g->add_input(), "frame", {-1, 3, S, S});
  AddValueInfo(g->add_input(), "crop", {-1, 3, S, S});
  std::int64_t layers = 0, H = 0;
  if (w.sequence) {
    layers = static_cast<std::int64_t>(w.sequence->lstm.size());
    H = w.sequence->lstm.back().hidden;
    AddValueInfo(g->add_input(), "x", {-1, -2, 3});
    AddValueInfo(g->add_input(), "h0", {layers, -1, H});
    AddValueInfo(g->add_input(), "c0", {layers, -1, H});
  }
  AddValueInfo(g->add_output(), "likelihoods", {-1, C});
  if (w.sequence) {
    AddValueInfo(g->add_output(), "h_n", {layers, -1, H});
    AddValueInfo(g->add_output(), "c_n", {layers, -1, H});
  }
  // (x - mean) * scale, then the backbone's channel order (lib/prediction's PreprocessImages).
  AddTensor(g, "pixel_mean", {1, 3, 1, 1},
            {static_cast<float>(w.pixel_mean_rgb[0]), static_cast<float>(w.pixel_mean_rgb[1]),
             static_cast<float>(w.pixel_mean_rgb[2])});
  AddTensor(g, "pixel_scale", {}, {static_cast<float>(w.pixel_scale)});
  if (w.bgr) AddInt64Tensor(g, "bgr_index", {3}, {2, 1, 0});
  for (std::size_t i = 0; i < w.layers.size(); ++i) {
    const BackboneLayer& l = w.layers[i];
    if (l.kind != BackboneLayer::Kind::kConv) continue;
    AddTensor(g, fmt::format("bb{}_W", i), {l.out, l.in, l.kernel[0], l.kernel[1]}, l.weight);
    AddTensor(g, fmt::format("bb{}_B", i), {l.out}, l.bias);
  }
  std::vector<std::string> parts;
  for (const std::string image : {"frame", "crop"}) {
    AddNode(g, "Sub", {image, "pixel_mean"}, {image + "_centred"});
    std::string a = image + "_scaled";
    AddNode(g, "Mul", {image + "_centred", "pixel_scale"}, {a});
    if (w.bgr) {
      AddIntAttr(AddNode(g, "Gather", {a, "bgr_index"}, {image + "_bgr"}), "axis", 1);
      a = image + "_bgr";
    }
    for (std::size_t i = 0; i < w.layers.size(); ++i) {
      const BackboneLayer& l = w.layers[i];
      const std::string out = fmt::format("{}_bb{}", image, i);
      onnx::NodeProto* n = nullptr;
      switch (l.kind) {
        case BackboneLayer::Kind::kConv:
          n = AddNode(g, "Conv", {a, fmt::format("bb{}_W", i), fmt::format("bb{}_B", i)}, {out});
          AddIntsAttr(n, "kernel_shape", {l.kernel[0], l.kernel[1]});
          AddIntsAttr(n, "strides", {l.stride[0], l.stride[1]});
          AddIntsAttr(n, "pads", {l.padding[0], l.padding[1], l.padding[0], l.padding[1]});
          AddIntsAttr(n, "dilations", {l.dilation[0], l.dilation[1]});
          break;
        case BackboneLayer::Kind::kRelu: AddNode(g, "Relu", {a}, {out}); break;
        case BackboneLayer::Kind::kMaxPool:
          n = AddNode(g, "MaxPool", {a}, {out});
          AddIntsAttr(n, "kernel_shape", {l.kernel[0], l.kernel[1]});
          AddIntsAttr(n, "strides", {l.stride[0], l.stride[1]});
          AddIntsAttr(n, "pads", {l.padding[0], l.padding[1], l.padding[0], l.padding[1]});
          AddIntsAttr(n, "dilations", {l.dilation[0], l.dilation[1]});
          AddIntAttr(n, "ceil_mode", l.ceil_mode ? 1 : 0);
          break;
        case BackboneLayer::Kind::kFlatten: AddIntAttr(AddNode(g, "Flatten", {a}, {out}), "axis", 1); break;
      }
      a = out;
    }
    AddIntAttr(AddNode(g, "Flatten", {a}, {image + "_features"}), "axis", 1);  // torch's flatten(1): C, H, W
    parts.push_back(image + "_features");
  }
  if (w.sequence) {
    const LstmBranch branch = AddLstmBranch(g, *w.sequence, "x", "h0", "c0");
    AddNode(g, "Squeeze", {branch.h_n.back(), "axis0"}, {"hidden_last"});  // N x H
    parts.push_back("hidden_last");
    AddIntAttr(AddNode(g, "Concat", branch.h_n, {"h_n"}), "axis", 0);
    AddIntAttr(AddNode(g, "Concat", branch.c_n, {"c_n"}), "axis", 0);
  }
  AddIntAttr(AddNode(g, "Concat", parts, {"head_input"}), "axis", 1);
  std::string a = "head_input";
  for (std::size_t l = 0; l < w.head.size(); ++l) {
    const auto& d = w.head[l];
    const std::string p = fmt::format("dense{}_", l);
    AddTensor(g, p + "weight_t", {d.input, d.output}, Transposed(d.weight, d.output, d.input));
    AddTensor(g, p + "bias", {d.output}, d.bias);
    AddNode(g, "MatMul", {a, p + "weight_t"}, {p + "mm"});
    AddNode(g, "Add", {p + "mm", p + "bias"}, {p + "out"});
    a = p + "out";
    if (l + 1 < w.head.size()) {
      AddNode(g, "Relu", {a}, {a + "_relu"});
      a += "_relu";
    }
  }
  AddIntAttr(AddNode(g, "Softmax", {a}, {"likelihoods"}), "axis", -1);
  return onnx_graph::CheckAndWrite(m, "image network", path);
}

}  // namespace handpose::exporter
