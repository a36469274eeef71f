// A trained contact-to-pose encoding (thesis §4.2) as the runtime holds it: the polynomial
// coefficients, the input conventions (lifted-finger value, leftmost-contact origin, the
// touch device's geometry for device-unit input) and the labelling pose database (full, or
// PCA-reduced). Poses: root translation = wrist in the tablet frame T (cm; x right, y down
// the screen, inches in the input), angles in radians. Immutable; share it between threads.
#pragma once

#include <array>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "handpose/runtime/kd_tree.hpp"
#include "handpose/runtime/runtime_file.hpp"

namespace handpose::runtime {

inline constexpr int kFingers = 5;
inline constexpr int kNumInputs = 15;
inline constexpr int kMaxFeatures = 816;
inline constexpr double kCmPerInch = 2.54;

enum class InputUnits { kInches = 0, kPixels = 1, kNormalized = 2 };
enum class Orientation { kPortrait = 0, kLandscape = 1, kLandscapeLeft = 2, kLandscapeRight = 3, kUpsideDown = 4 };

// The touch screen (docs/touch-formats.md): sizes of the VIEW, raw frame rotated by orientation.
struct Device {
  std::string model = "iPad 2";
  double width_in = 1024.0 / 132.0, height_in = 768.0 / 132.0;
  int width_px = 1024, height_px = 768;  // 0: unknown (pixel input refused)
  Orientation orientation = Orientation::kLandscape;
  bool bottom_left_origin = false;
  // Raw device coordinates -> view inches; false when pixels are asked for without a pixel size.
  bool ToInches(double x, double y, InputUnits units, double* x_in, double* y_in) const;
};

const char* OrientationName(Orientation orientation);
double WrapAngleRad(double angle_rad);  // to (-pi, pi]
int NumFeatures(int degree);            // 16, 136, 816 for degree 1, 2, 3
// phi(u) in the order of docs/estimation.md; `phi` holds NumFeatures(degree) values.
void ExpandFeatures(int degree, const double* u, double* phi);

// Everything an estimation runtime file holds (docs/runtime-format.md, kind 1).
struct EstimationModelData {
  int degree = 2;  // 1 linear, 2 quadratic, 3 cubic
  std::vector<std::string> dof_names;
  std::vector<std::uint8_t> angular, wraps;
  Eigen::MatrixXd coefficients;  // n_dof x NumFeatures(degree)
  double lifted_value_in = -1.0;
  Device device;
  // Labelling pose space: point = q .* space_scale, wrapping DOFs unwrapped around space_center;
  // reduced databases store basis^T (point - space_mean) (basis n_dof x D orthonormal).
  Eigen::VectorXd space_scale, space_center;
  Eigen::MatrixXd database;      // D x M: the database's pose-space points (projected when reduced)
  Eigen::MatrixXd basis;         // n_dof x D, empty for the full database
  Eigen::VectorXd space_mean;    // n_dof, with basis
  double explained_variance = 1.0;  // of the kept components (1 for the full database)
  std::vector<std::string> provenance;  // "key=value" lines

  RuntimeFile ToFile() const;
  // Validates every record (kFormat errors naming the file and record).
  static EstimationModelData FromFile(const RuntimeFile& file);
};

class EstimationModel {
 public:
  explicit EstimationModel(EstimationModelData data);
  static std::shared_ptr<const EstimationModel> Load(const std::string& path);
  static std::shared_ptr<const EstimationModel> FromBytes(const unsigned char* bytes, std::size_t size,
                                                          const std::string& source = "<memory>");

  const EstimationModelData& data() const { return data_; }
  int num_dofs() const { return static_cast<int>(data_.dof_names.size()); }
  int num_features() const { return static_cast<int>(data_.coefficients.cols()); }
  int space_dim() const { return static_cast<int>(data_.database.rows()); }
  int root_tx() const { return root_tx_; }
  int root_ty() const { return root_ty_; }
  const KdTree& tree() const { return tree_; }
  const std::vector<int>& wrap_dofs() const { return wrap_dofs_; }
  // Labelling in the KD-tree's frame, linear in the features phi: a pose's rotated database
  // point is labelling_map() * phi + labelling_wrap_map() * c + labelling_offset(), c_j the
  // wrap correction of wrap_dofs()[j] (its unwrapped-around-the-centre value minus
  // space_scale * its raw value). Lets all assignments of a frame be mapped in one product.
  const Eigen::MatrixXd& labelling_map() const { return labelling_map_; }
  const Eigen::MatrixXd& labelling_wrap_map() const { return labelling_wrap_map_; }
  const Eigen::VectorXd& labelling_offset() const { return labelling_offset_; }

 private:
  EstimationModelData data_;
  KdTree tree_;
  int root_tx_ = -1, root_ty_ = -1;
  std::vector<int> wrap_dofs_;
  Eigen::MatrixXd labelling_map_, labelling_wrap_map_;
  Eigen::VectorXd labelling_offset_;
};

}  // namespace handpose::runtime
