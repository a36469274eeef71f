#include "handpose/runtime/estimation_model.hpp"

#include <cmath>
#include <numbers>

#include "model_records.hpp"

namespace handpose::runtime {

double WrapAngleRad(double a) {
  // Same definition as handpose::WrapAngleRad (core/units), so results match bit for bit.
  a = std::remainder(a, 2.0 * std::numbers::pi);
  if (a <= -std::numbers::pi) a += 2.0 * std::numbers::pi;
  return a;
}

int NumFeatures(int degree) {
  long long c = 1;
  for (int i = 1; i <= degree; ++i) c = c * (kNumInputs + i) / i;
  return static_cast<int>(c);
}

void ExpandFeatures(int degree, const double* u, double* phi) {
  int k = 0;
  phi[k++] = 1.0;
  for (int i = 0; i < kNumInputs; ++i) phi[k++] = u[i];
  if (degree >= 2)
    for (int i = 0; i < kNumInputs; ++i)
      for (int j = i; j < kNumInputs; ++j) phi[k++] = u[i] * u[j];
  if (degree >= 3)
    for (int i = 0; i < kNumInputs; ++i)
      for (int j = i; j < kNumInputs; ++j) {
        const double uij = u[i] * u[j];
        for (int l = j; l < kNumInputs; ++l) phi[k++] = uij * u[l];
      }
}

const char* OrientationName(Orientation o) {
  switch (o) {
    case Orientation::kPortrait: return "portrait";
    case Orientation::kLandscape: return "landscape";
    case Orientation::kLandscapeLeft: return "landscape-left";
    case Orientation::kLandscapeRight: return "landscape-right";
    case Orientation::kUpsideDown: return "upside-down";
  }
  return "?";
}

bool Device::ToInches(double x, double y, InputUnits units, double* x_in, double* y_in) const {
  if (units == InputUnits::kInches) {
    *x_in = x;
    *y_in = y;
    return true;
  }
  const bool swap = orientation == Orientation::kLandscapeLeft || orientation == Orientation::kLandscapeRight;
  double u = x, v = y;
  if (units == InputUnits::kPixels) {
    if (width_px <= 0 || height_px <= 0) return false;
    u = x / (swap ? height_px : width_px);
    v = y / (swap ? width_px : height_px);
  }
  if (bottom_left_origin) v = 1.0 - v;
  double xn = u, yn = v;
  switch (orientation) {
    case Orientation::kPortrait:
    case Orientation::kLandscape: break;
    case Orientation::kUpsideDown: xn = 1.0 - u; yn = 1.0 - v; break;
    case Orientation::kLandscapeLeft: xn = 1.0 - v; yn = u; break;
    case Orientation::kLandscapeRight: xn = v; yn = 1.0 - u; break;
  }
  *x_in = xn * width_in;
  *y_in = yn * height_in;
  return true;
}

namespace {

const char* EncodingName(int degree) { return degree == 1 ? "linear" : degree == 2 ? "quadratic" : "cubic"; }

std::vector<double> RowMajor(const Eigen::MatrixXd& m) {
  std::vector<double> v(static_cast<std::size_t>(m.size()));
  Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(v.data(), m.rows(), m.cols()) = m;
  return v;
}

Eigen::MatrixXd FromRowMajor(const std::vector<double>& v, std::uint64_t rows, std::uint64_t cols) {
  return Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(
      v.data(), static_cast<Eigen::Index>(rows), static_cast<Eigen::Index>(cols));
}

std::vector<double> ToStd(const Eigen::VectorXd& v) { return {v.data(), v.data() + v.size()}; }

double Scalar(const RuntimeFile& f, const std::string& name) {
  const double v = f.Get(name, DType::kF64, {}).f64[0];
  if (!std::isfinite(v)) Bad(f, name, "a finite value", "NaN/inf");
  return v;
}

}  // namespace

RuntimeFile EstimationModelData::ToFile() const {
  RuntimeFile f;
  f.kind = ModelKind::kEstimation;
  const auto n = static_cast<std::uint64_t>(dof_names.size());
  f.Put("format", std::vector<std::string>{"handpose.runtime.estimation"});
  f.Put("estimation/encoding", std::vector<std::string>{EncodingName(degree)});
  f.Put("estimation/coefficients", RowMajor(coefficients),
        {static_cast<std::uint64_t>(coefficients.rows()), static_cast<std::uint64_t>(coefficients.cols())});
  f.Put("input/lifted_value_in", std::vector<double>{lifted_value_in}, {});
  f.Put("input/origin", std::vector<std::string>{"leftmost_contact"});
  f.Put("input/position_units", std::vector<std::string>{"in"});
  f.Put("device/model", std::vector<std::string>{device.model});
  f.Put("device/size_in", std::vector<double>{device.width_in, device.height_in}, {2});
  f.Put("device/size_px", std::vector<std::int64_t>{device.width_px, device.height_px}, {2});
  f.Put("device/orientation", std::vector<std::string>{OrientationName(device.orientation)});
  f.Put("device/raw_origin", std::vector<std::string>{device.bottom_left_origin ? "bottom-left" : "top-left"});
  std::vector<std::string> units;
  for (std::uint8_t a : angular) units.push_back(a ? "rad" : "cm");
  f.Put("pose/dof_names", dof_names);
  f.Put("pose/dof_units", units);
  f.Put("pose/dof_wraps", wraps, {n});
  f.Put("labelling/space_scale", ToStd(space_scale), {n});
  f.Put("labelling/space_center", ToStd(space_center), {n});
  f.Put("labelling/points", RowMajor(database.transpose()),
        {static_cast<std::uint64_t>(database.cols()), static_cast<std::uint64_t>(database.rows())});
  f.Put("labelling/reduction", std::vector<std::string>{basis.size() == 0 ? "none" : "pca"});
  if (basis.size() != 0) {
    f.Put("labelling/basis", RowMajor(basis.transpose()),
          {static_cast<std::uint64_t>(basis.cols()), static_cast<std::uint64_t>(basis.rows())});
    f.Put("labelling/space_mean", ToStd(space_mean), {n});
  }
  f.Put("labelling/explained_variance", std::vector<double>{explained_variance}, {});
  f.Put("provenance", provenance);
  return f;
}

EstimationModelData EstimationModelData::FromFile(const RuntimeFile& f) {
  if (f.kind != ModelKind::kEstimation)
    throw RuntimeError(Status::kKind, f.source + ": expected an estimation model (kind 1), got a grasp-prediction model");
  if (OneString(f, "format") != "handpose.runtime.estimation")
    Bad(f, "format", "'handpose.runtime.estimation'", "'" + OneString(f, "format") + "'");
  EstimationModelData m;
  const std::string& enc = OneString(f, "estimation/encoding");
  m.degree = enc == "linear" ? 1 : enc == "quadratic" ? 2 : enc == "cubic" ? 3 : 0;
  if (m.degree == 0) Bad(f, "estimation/encoding", "linear, quadratic or cubic", "'" + enc + "'");
  const Record& names = f.Get("pose/dof_names", DType::kStrings, {0});
  const std::uint64_t n = names.shape[0];
  if (n < 3 || n > 1024) Bad(f, "pose/dof_names", "3..1024 DOFs", std::to_string(n));
  m.dof_names = names.strings;
  const Record& units = f.Get("pose/dof_units", DType::kStrings, {n});
  for (std::uint64_t d = 0; d < n; ++d) {
    if (units.strings[d] != "rad" && units.strings[d] != "cm")
      Bad(f, "pose/dof_units[" + std::to_string(d) + "]", "'rad' or 'cm'", "'" + units.strings[d] + "'");
    m.angular.push_back(units.strings[d] == "rad" ? 1 : 0);
  }
  m.wraps = f.Get("pose/dof_wraps", DType::kU8, {n}).u8;
  for (std::uint64_t d = 0; d < n; ++d)
    if (m.wraps[d] > 1 || (m.wraps[d] && !m.angular[d]))
      Bad(f, "pose/dof_wraps[" + std::to_string(d) + "]", "0, or 1 for an angle", std::to_string(m.wraps[d]));
  const auto features = static_cast<std::uint64_t>(NumFeatures(m.degree));
  m.coefficients = FromRowMajor(f.Get("estimation/coefficients", DType::kF64, {n, features}).f64, n, features);
  if (!m.coefficients.allFinite()) Bad(f, "estimation/coefficients", "finite values", "NaN/inf");
  m.lifted_value_in = Scalar(f, "input/lifted_value_in");
  if (OneString(f, "input/origin") != "leftmost_contact")
    Bad(f, "input/origin", "'leftmost_contact'", "'" + OneString(f, "input/origin") + "'");
  if (OneString(f, "input/position_units") != "in")
    Bad(f, "input/position_units", "'in'", "'" + OneString(f, "input/position_units") + "'");
  m.device.model = OneString(f, "device/model");
  const auto& size_in = f.Get("device/size_in", DType::kF64, {2}).f64;
  const auto& size_px = f.Get("device/size_px", DType::kI64, {2}).i64;
  if (!(size_in[0] > 0 && size_in[1] > 0 && std::isfinite(size_in[0]) && std::isfinite(size_in[1])))
    Bad(f, "device/size_in", "a positive finite size", "(" + std::to_string(size_in[0]) + ", " + std::to_string(size_in[1]) + ")");
  if (size_px[0] < 0 || size_px[1] < 0 || size_px[0] > 1000000 || size_px[1] > 1000000)
    Bad(f, "device/size_px", "0 (unknown) or a pixel size", "(" + std::to_string(size_px[0]) + ", " + std::to_string(size_px[1]) + ")");
  m.device.width_in = size_in[0];
  m.device.height_in = size_in[1];
  m.device.width_px = static_cast<int>(size_px[0]);
  m.device.height_px = static_cast<int>(size_px[1]);
  const std::string& orient = OneString(f, "device/orientation");
  bool known = false;
  for (int o = 0; o <= 4; ++o)
    if (orient == OrientationName(static_cast<Orientation>(o))) {
      m.device.orientation = static_cast<Orientation>(o);
      known = true;
    }
  if (!known) Bad(f, "device/orientation", "portrait|landscape|landscape-left|landscape-right|upside-down", "'" + orient + "'");
  const std::string& origin = OneString(f, "device/raw_origin");
  if (origin != "top-left" && origin != "bottom-left") Bad(f, "device/raw_origin", "top-left or bottom-left", "'" + origin + "'");
  m.device.bottom_left_origin = origin == "bottom-left";

  const auto vec = [&](const std::string& name) {
    const auto& v = f.Get(name, DType::kF64, {n}).f64;
    Eigen::VectorXd out = Eigen::Map<const Eigen::VectorXd>(v.data(), static_cast<Eigen::Index>(n));
    if (!out.allFinite()) Bad(f, name, "finite values", "NaN/inf");
    return out;
  };
  m.space_scale = vec("labelling/space_scale");
  m.space_center = vec("labelling/space_center");
  const std::string& reduction = OneString(f, "labelling/reduction");
  if (reduction != "none" && reduction != "pca") Bad(f, "labelling/reduction", "none or pca", "'" + reduction + "'");
  const Record& points = f.Get("labelling/points", DType::kF64, {0, 0});
  const std::uint64_t rows = points.shape[0], dims = points.shape[1];
  if (rows == 0) Bad(f, "labelling/points", "a non-empty pose database", "0 poses");
  if (reduction == "none" && dims != n) Bad(f, "labelling/points", std::to_string(n) + " columns (one per DOF)", std::to_string(dims));
  if (reduction == "pca" && (dims == 0 || dims > n))
    Bad(f, "labelling/points", "1.." + std::to_string(n) + " PCA coordinates", std::to_string(dims));
  m.database = FromRowMajor(points.f64, rows, dims).transpose();
  if (!m.database.allFinite()) Bad(f, "labelling/points", "finite values", "NaN/inf");
  if (reduction == "pca") {
    m.basis = FromRowMajor(f.Get("labelling/basis", DType::kF64, {dims, n}).f64, dims, n).transpose();
    if (!m.basis.allFinite()) Bad(f, "labelling/basis", "finite values", "NaN/inf");
    m.space_mean = vec("labelling/space_mean");
  }
  m.explained_variance = Scalar(f, "labelling/explained_variance");
  m.provenance = f.Get("provenance", DType::kStrings, {0}).strings;
  return m;
}

EstimationModel::EstimationModel(EstimationModelData data) : data_(std::move(data)) {
  const int n = static_cast<int>(data_.dof_names.size());
  for (int d = 0; d < n; ++d) {
    if (data_.dof_names[d] == "root_tx") root_tx_ = d;
    if (data_.dof_names[d] == "root_ty") root_ty_ = d;
    if (data_.wraps[static_cast<std::size_t>(d)]) wrap_dofs_.push_back(d);
  }
  if (root_tx_ < 0 || root_ty_ < 0 || data_.angular[static_cast<std::size_t>(root_tx_)] ||
      data_.angular[static_cast<std::size_t>(root_ty_)])
    throw RuntimeError(Status::kFormat, "estimation model: expected translation DOFs named root_tx and root_ty (cm)");
  if (data_.coefficients.rows() != n || data_.coefficients.cols() != NumFeatures(data_.degree))
    throw RuntimeError(Status::kFormat, "estimation model: coefficient matrix does not fit the DOFs and encoding");
  tree_ = KdTree(data_.database);
  // point = basis^T (mapped - space_mean) (identity and 0 for the full database).
  Eigen::MatrixXd to_point = Eigen::MatrixXd::Identity(n, n);
  Eigen::VectorXd point_offset = Eigen::VectorXd::Zero(n);
  if (data_.basis.size() != 0) {
    to_point = data_.basis.transpose();
    point_offset = -(to_point * data_.space_mean);
  }
  const Eigen::MatrixXd to_rotated = tree_.rotation_t() * to_point;
  labelling_map_ = to_rotated * data_.space_scale.asDiagonal() * data_.coefficients;
  labelling_wrap_map_.resize(to_rotated.rows(), static_cast<Eigen::Index>(wrap_dofs_.size()));
  for (std::size_t j = 0; j < wrap_dofs_.size(); ++j)
    labelling_wrap_map_.col(static_cast<Eigen::Index>(j)) = to_rotated.col(wrap_dofs_[j]);
  labelling_offset_ = tree_.rotation_t() * point_offset - tree_.rotated_mean();
}

std::shared_ptr<const EstimationModel> EstimationModel::Load(const std::string& path) {
  return std::make_shared<const EstimationModel>(EstimationModelData::FromFile(ReadRuntimeFile(path)));
}

std::shared_ptr<const EstimationModel> EstimationModel::FromBytes(const unsigned char* bytes, std::size_t size,
                                                                  const std::string& source) {
  return std::make_shared<const EstimationModel>(EstimationModelData::FromFile(Parse(bytes, size, source)));
}

}  // namespace handpose::runtime
