// A trained grasp-prediction network (thesis §6.5.2 gaze, §7.2 VR) as the runtime holds it:
// per-channel input standardisation, an LSTM stack and a dense head giving per-class
// likelihoods (softmax over idle + K grasps), the window length L it was trained with, and
// optional per-class hand-pose templates (§8) blended by the likelihoods. float32 weights in
// PyTorch's layout (gates i, f, g, o). Immutable; share it between threads.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "handpose/runtime/runtime_file.hpp"

namespace handpose::runtime {

using MatrixRf = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

struct LstmLayerData {
  MatrixRf w_ih, w_hh;            // 4H x input, 4H x H
  Eigen::VectorXf b_ih, b_hh;     // 4H
  int input() const { return static_cast<int>(w_ih.cols()); }
  int hidden() const { return static_cast<int>(w_hh.cols()); }
};

struct DenseLayerData {
  MatrixRf weight;          // output x input
  Eigen::VectorXf bias;     // output
};

// Everything a grasp-prediction runtime file holds (docs/runtime-format.md, kind 2).
struct GraspModelData {
  std::string network;  // "gaze", "vr-hand", "vr-gaze", "vr-combined"
  std::vector<std::string> class_names, channel_names;
  Eigen::VectorXf mean, stddev;  // per channel: z = (x - mean) / stddev
  int valid_channel = -1;        // >= 0: a frame with 0 in this channel enters as all zeros
  int sequence_length = 0;       // L
  std::vector<LstmLayerData> lstm;
  std::vector<DenseLayerData> dense;  // ReLU between layers; the last outputs the logits
  // Grasp pose templates (optional): column c is class c's hand pose.
  std::vector<std::string> template_dof_names;
  std::vector<std::uint8_t> template_wraps;  // 1: an angle blended on the circle
  Eigen::MatrixXd templates;                 // n_dof x classes, empty without templates
  std::vector<std::string> provenance;

  int num_channels() const { return static_cast<int>(channel_names.size()); }
  int num_classes() const { return static_cast<int>(class_names.size()); }
  RuntimeFile ToFile() const;
  // Validates every record and the layer shapes (kFormat errors naming the file and record).
  static GraspModelData FromFile(const RuntimeFile& file);
  // Shape and value checks shared by FromFile and the GraspModel constructor; "" when valid.
  std::string Check() const;
};

class GraspModel {
 public:
  explicit GraspModel(GraspModelData data);  // RuntimeError(kFormat) when Check() fails
  static std::shared_ptr<const GraspModel> Load(const std::string& path);
  static std::shared_ptr<const GraspModel> FromBytes(const unsigned char* bytes, std::size_t size,
                                                     const std::string& source = "<memory>");
  const GraspModelData& data() const { return data_; }
  int num_channels() const { return data_.num_channels(); }
  int num_classes() const { return data_.num_classes(); }
  int hidden() const { return data_.lstm.back().hidden(); }
  // Layer-0 bias b_ih + b_hh, added once when a sample's input projection is cached.
  const Eigen::VectorXf& input_bias() const { return input_bias_; }

 private:
  GraspModelData data_;
  Eigen::VectorXf input_bias_;
};

}  // namespace handpose::runtime
