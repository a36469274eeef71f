#include "handpose/core/config_keys.hpp"
#include "handpose/kinematics/hand_model.hpp"

#include <cmath>
#include <initializer_list>
#include <numbers>
#include <optional>
#include <unordered_map>
#include <utility>

#include <fmt/format.h>
#include <toml++/toml.h>

#include "handpose/core/atomic_file.hpp"
#include "handpose/core/error.hpp"
#include "handpose/core/rng.hpp"
#include "handpose/core/units.hpp"

namespace handpose::kinematics {

std::string_view FingerName(Finger finger) {
  switch (finger) {
    case Finger::kThumb: return "thumb";
    case Finger::kIndex: return "index";
    case Finger::kMiddle: return "middle";
    case Finger::kRing: return "ring";
    case Finger::kLittle: return "little";
  }
  return "?";
}

std::string_view JointTypeName(JointType type) {
  switch (type) {
    case JointType::kFree: return "free";
    case JointType::kBall: return "ball";
    case JointType::kHinge: return "hinge";
    case JointType::kUniversal: return "universal";
    case JointType::kFixed: return "fixed";
  }
  return "?";
}

namespace {

constexpr double kPi = std::numbers::pi;

Eigen::Matrix3d RotationZyx(double rz, double ry, double rx) {
  return (Eigen::AngleAxisd(rz, Eigen::Vector3d::UnitZ()) *
          Eigen::AngleAxisd(ry, Eigen::Vector3d::UnitY()) *
          Eigen::AngleAxisd(rx, Eigen::Vector3d::UnitX()))
      .toRotationMatrix();
}

// Collects the source name and builds "FILE:LINE: WHERE: MESSAGE" errors.
class Parser {
 public:
  explicit Parser(std::string source) : source_(std::move(source)) {}

  [[noreturn]] void Fail(const toml::node* node, const std::string& where,
                         const std::string& message) const {
    std::string location = source_;
    if (node != nullptr && node->source().begin.line > 0) {
      location += fmt::format(":{}", node->source().begin.line);
    }
    if (where.empty()) throw ConfigError(fmt::format("{}: {}", location, message));
    throw ConfigError(fmt::format("{}: {}: {}", location, where, message));
  }

  void CheckKeys(const toml::table& table, const std::string& where,
                 std::initializer_list<std::string_view> allowed) const {
    RejectUnknownKeys(table, std::vector<std::string>(allowed.begin(), allowed.end()),
                      where.empty() ? source_ : fmt::format("{}: {}", source_, where));
  }

  const toml::node* Require(const toml::table& table, const std::string& where,
                            std::string_view key) const {
    const toml::node* node = table.get(key);
    if (node == nullptr) Fail(&table, where, fmt::format("missing required key '{}'", key));
    return node;
  }

  std::string String(const toml::table& table, const std::string& where, std::string_view key) const {
    const toml::node* node = Require(table, where, key);
    std::optional<std::string> value = node->value_exact<std::string>();
    if (!value) Fail(node, where, fmt::format("'{}': expected a string, got {}", key, TypeOf(*node)));
    if (value->empty()) Fail(node, where, fmt::format("'{}': expected a non-empty string", key));
    return *value;
  }

  double Number(const toml::node& node, const std::string& where, const std::string& what) const {
    if (!node.is_number()) Fail(&node, where, fmt::format("{}: expected a number, got {}", what, TypeOf(node)));
    const double value = *node.value<double>();
    if (!std::isfinite(value)) Fail(&node, where, fmt::format("{}: expected a finite number, got {}", what, value));
    return value;
  }

  Eigen::Vector3d Vec3(const toml::node& node, const std::string& where, std::string_view key) const {
    const toml::array* array = node.as_array();
    if (array == nullptr || array->size() != 3) {
      Fail(&node, where, fmt::format("'{}': expected an array of 3 numbers, got {}", key, Describe(node)));
    }
    Eigen::Vector3d v;
    for (int i = 0; i < 3; ++i) v[i] = Number(*array->get(i), where, fmt::format("'{}'[{}]", key, i));
    return v;
  }

  // `count` pairs [lower, upper] with lower <= upper.
  std::vector<std::pair<double, double>> Pairs(const toml::table& table, const std::string& where,
                                               std::string_view key, int count) const {
    const toml::node* node = Require(table, where, key);
    const toml::array* array = node->as_array();
    if (array == nullptr || static_cast<int>(array->size()) != count) {
      Fail(node, where, fmt::format("'{}': expected an array of {} [lower, upper] pairs, got {}", key,
                                    count, Describe(*node)));
    }
    std::vector<std::pair<double, double>> pairs;
    for (int i = 0; i < count; ++i) {
      const toml::node& item = *array->get(i);
      const toml::array* pair = item.as_array();
      if (pair == nullptr || pair->size() != 2) {
        Fail(&item, where, fmt::format("'{}'[{}]: expected [lower, upper], got {}", key, i, Describe(item)));
      }
      const double lo = Number(*pair->get(0), where, fmt::format("'{}'[{}][0]", key, i));
      const double hi = Number(*pair->get(1), where, fmt::format("'{}'[{}][1]", key, i));
      if (lo > hi) {
        Fail(&item, where, fmt::format("'{}'[{}]: expected lower <= upper, got [{}, {}]", key, i, lo, hi));
      }
      pairs.emplace_back(lo, hi);
    }
    return pairs;
  }

  static std::string TypeOf(const toml::node& node) {
    switch (node.type()) {
      case toml::node_type::string: return "a string";
      case toml::node_type::integer: return "an integer";
      case toml::node_type::floating_point: return "a float";
      case toml::node_type::boolean: return "a boolean";
      case toml::node_type::array: return "an array";
      case toml::node_type::table: return "a table";
      default: return "a date/time";
    }
  }
  static std::string Describe(const toml::node& node) {
    if (const toml::array* a = node.as_array()) return fmt::format("an array of {}", a->size());
    return TypeOf(node);
  }

  const std::string& source() const { return source_; }

 private:
  std::string source_;
};

const toml::array* OptionalArrayOfTables(const Parser& p, const toml::table& root, std::string_view key) {
  const toml::node* node = root.get(key);
  if (node == nullptr) return nullptr;
  const toml::array* array = node->as_array();
  if (array == nullptr || !array->is_array_of_tables()) {
    p.Fail(node, "", fmt::format("'{}': expected an array of tables ([[{}]]), got {}", key, key,
                                 Parser::TypeOf(*node)));
  }
  return array;
}

struct RawJoint {
  std::string name;
  std::string parent;
  const toml::table* table = nullptr;
};

}  // namespace

class HandModelBuilder {
 public:
  static HandModel Build(const toml::table& root, const Parser& p);

 private:
  static void AddDofs(HandModel* model, const toml::table& t, const Parser& p, const std::string& where,
                      int joint_index);
  static Site ParseSite(const HandModel& model, const toml::table& t, const Parser& p,
                        const std::string& where, std::string_view name_key);
};

void HandModelBuilder::AddDofs(HandModel* model, const toml::table& t, const Parser& p,
                               const std::string& where, int joint_index) {
  Joint& joint = model->joints_[joint_index];
  const std::string type_name = p.String(t, where, "type");
  auto add = [&](std::string suffix, DofKind kind, const Eigen::Vector3d& axis, double lo, double hi) {
    Dof dof;
    dof.name = joint.name + "_" + suffix;
    dof.joint = joint_index;
    dof.kind = kind;
    dof.axis_local = axis;
    for (int k = 0; k < 3; ++k) {
      if (axis == Eigen::Vector3d::Unit(k)) dof.axis_id = k;
    }
    if (kind == DofKind::kRotation) {
      dof.lower = lo * kRadPerDeg;
      dof.upper = hi * kRadPerDeg;
      dof.wraps = dof.lower <= -kPi + 1e-9 && dof.upper >= kPi - 1e-9;
    } else {
      dof.lower = lo;
      dof.upper = hi;
    }
    model->dofs_.push_back(std::move(dof));
  };
  const Eigen::Vector3d ex = Eigen::Vector3d::UnitX();
  const Eigen::Vector3d ey = Eigen::Vector3d::UnitY();
  const Eigen::Vector3d ez = Eigen::Vector3d::UnitZ();
  joint.first_dof = model->num_dofs();

  if (type_name == "free") {
    joint.type = JointType::kFree;
    p.CheckKeys(t, where, {"name", "parent", "type", "offset_cm", "rotation_zyx_deg", "limits_cm", "limits_deg"});
    const auto lim_t = p.Pairs(t, where, "limits_cm", 3);
    const auto lim_r = p.Pairs(t, where, "limits_deg", 3);
    add("tx", DofKind::kTranslation, ex, lim_t[0].first, lim_t[0].second);
    add("ty", DofKind::kTranslation, ey, lim_t[1].first, lim_t[1].second);
    add("tz", DofKind::kTranslation, ez, lim_t[2].first, lim_t[2].second);
    add("rz", DofKind::kRotation, ez, lim_r[0].first, lim_r[0].second);
    add("ry", DofKind::kRotation, ey, lim_r[1].first, lim_r[1].second);
    add("rx", DofKind::kRotation, ex, lim_r[2].first, lim_r[2].second);
  } else if (type_name == "ball") {
    joint.type = JointType::kBall;
    p.CheckKeys(t, where, {"name", "parent", "type", "offset_cm", "rotation_zyx_deg", "limits_deg"});
    const auto lim = p.Pairs(t, where, "limits_deg", 3);
    add("rz", DofKind::kRotation, ez, lim[0].first, lim[0].second);
    add("ry", DofKind::kRotation, ey, lim[1].first, lim[1].second);
    add("rx", DofKind::kRotation, ex, lim[2].first, lim[2].second);
  } else if (type_name == "universal") {
    joint.type = JointType::kUniversal;
    p.CheckKeys(t, where, {"name", "parent", "type", "offset_cm", "rotation_zyx_deg", "axes", "limits_deg"});
    std::array<std::string, 2> axes = {"z", "y"};
    if (const toml::node* node = t.get("axes")) {
      const toml::array* array = node->as_array();
      if (array == nullptr || array->size() != 2 || !array->get(0)->is_string() || !array->get(1)->is_string()) {
        p.Fail(node, where, "'axes': expected two axis names such as [\"z\", \"y\"], got " + Parser::Describe(*node));
      }
      for (int i = 0; i < 2; ++i) axes[i] = *array->get(i)->value<std::string>();
      for (const std::string& a : axes) {
        if (a != "x" && a != "y" && a != "z") {
          p.Fail(node, where, fmt::format("'axes': expected \"x\", \"y\" or \"z\", got \"{}\"", a));
        }
      }
      if (axes[0] == axes[1]) p.Fail(node, where, "'axes': expected two different axes, got \"" + axes[0] + "\" twice");
    }
    const auto lim = p.Pairs(t, where, "limits_deg", 2);
    for (int i = 0; i < 2; ++i) {
      const int k = axes[i][0] - 'x';
      add("r" + axes[i], DofKind::kRotation, Eigen::Vector3d::Unit(k), lim[i].first, lim[i].second);
    }
  } else if (type_name == "hinge") {
    joint.type = JointType::kHinge;
    p.CheckKeys(t, where, {"name", "parent", "type", "offset_cm", "rotation_zyx_deg", "axis", "limits_deg"});
    const toml::node* axis_node = p.Require(t, where, "axis");
    Eigen::Vector3d axis = p.Vec3(*axis_node, where, "axis");
    if (axis.norm() < 1e-9) p.Fail(axis_node, where, "'axis': expected a non-zero vector, got [0, 0, 0]");
    axis.normalize();
    // Snap near-exact unit axes so the fast coordinate-axis path is used.
    std::string suffix = "angle";
    for (int k = 0; k < 3; ++k) {
      if ((axis - Eigen::Vector3d::Unit(k)).norm() < 1e-12) {
        axis = Eigen::Vector3d::Unit(k);
        suffix = std::string("r") + static_cast<char>('x' + k);
      }
    }
    const auto lim = p.Pairs(t, where, "limits_deg", 1);
    add(suffix, DofKind::kRotation, axis, lim[0].first, lim[0].second);
  } else if (type_name == "fixed") {
    joint.type = JointType::kFixed;
    p.CheckKeys(t, where, {"name", "parent", "type", "offset_cm", "rotation_zyx_deg"});
  } else {
    p.Fail(t.get("type"), where,
           fmt::format("'type': expected one of free, ball, hinge, universal, fixed, got \"{}\"", type_name));
  }
  joint.num_dofs = model->num_dofs() - joint.first_dof;
}

Site HandModelBuilder::ParseSite(const HandModel& model, const toml::table& t, const Parser& p,
                                 const std::string& where, std::string_view name_key) {
  p.CheckKeys(t, where, {name_key, "joint", "offset_cm"});
  Site site;
  site.name = p.String(t, where, name_key);
  const std::string joint = p.String(t, where, "joint");
  site.joint = model.FindJoint(joint);
  if (site.joint < 0) p.Fail(t.get("joint"), where, fmt::format("'joint': unknown joint \"{}\"", joint));
  site.offset_cm = p.Vec3(*p.Require(t, where, "offset_cm"), where, "offset_cm");
  return site;
}

HandModel HandModelBuilder::Build(const toml::table& root, const Parser& p) {
  HandModel model;
  p.CheckKeys(root, "", {"model", "joint", "fingertip", "marker"});

  const toml::table* header = root.get_as<toml::table>("model");
  if (header == nullptr) p.Fail(root.get("model"), "", "missing table [model] (name, side)");
  p.CheckKeys(*header, "[model]", {"name", "side"});
  model.name_ = p.String(*header, "[model]", "name");
  model.side_ = p.String(*header, "[model]", "side");
  if (model.side_ != "right" && model.side_ != "left") {
    p.Fail(header->get("side"), "[model]", "'side': expected \"right\" or \"left\", got \"" + model.side_ + "\"");
  }

  // Read names first so that joints may be listed in any order.
  const toml::array* joint_array = OptionalArrayOfTables(p, root, "joint");
  if (joint_array == nullptr || joint_array->empty()) p.Fail(&root, "", "no [[joint]] tables");
  std::vector<RawJoint> raw;
  std::unordered_map<std::string, int> raw_index;
  for (std::size_t i = 0; i < joint_array->size(); ++i) {
    const toml::table& t = *joint_array->get(i)->as_table();
    RawJoint r;
    r.table = &t;
    r.name = p.String(t, fmt::format("joint #{}", i + 1), "name");
    const std::string where = "joint '" + r.name + "'";
    r.parent = p.String(t, where, "parent");
    if (!raw_index.emplace(r.name, static_cast<int>(i)).second) {
      p.Fail(&t, where, "duplicate joint name (first defined at line " +
                            std::to_string(raw[raw_index[r.name]].table->source().begin.line) + ")");
    }
    if (r.name == "world") p.Fail(&t, where, "the name \"world\" is reserved for the root's parent");
    raw.push_back(std::move(r));
  }
  int root_count = 0;
  for (const RawJoint& r : raw) {
    const std::string where = "joint '" + r.name + "'";
    if (r.parent == "world") {
      if (++root_count > 1) p.Fail(r.table, where, "a second joint with parent \"world\" (expected exactly one root)");
    } else if (r.parent == r.name) {
      p.Fail(r.table->get("parent"), where, "'parent': a joint cannot be its own parent");
    } else if (!raw_index.contains(r.parent)) {
      p.Fail(r.table->get("parent"), where, fmt::format("'parent': unknown joint \"{}\"", r.parent));
    }
  }
  if (root_count == 0) p.Fail(&root, "", "no root joint (expected exactly one joint with parent = \"world\")");

  // Parents-first order, keeping the file order where it already is parents-first.
  std::vector<int> order;
  std::vector<bool> placed(raw.size(), false);
  std::unordered_map<std::string, int> placed_index;
  while (order.size() < raw.size()) {
    bool progress = false;
    for (std::size_t i = 0; i < raw.size(); ++i) {
      if (placed[i]) continue;
      if (raw[i].parent == "world" || placed_index.contains(raw[i].parent)) {
        placed_index[raw[i].name] = static_cast<int>(order.size());
        order.push_back(static_cast<int>(i));
        placed[i] = true;
        progress = true;
      }
    }
    if (!progress) {
      // Every unplaced joint is on or below a cycle: walk parents until a repeat.
      int at = 0;
      while (placed[at]) ++at;
      std::vector<int> path;
      std::vector<bool> seen(raw.size(), false);
      while (!seen[at]) {
        seen[at] = true;
        path.push_back(at);
        at = raw_index[raw[at].parent];
      }
      std::string cycle = raw[at].name;
      for (int j = raw_index[raw[at].parent]; ; j = raw_index[raw[j].parent]) {
        cycle += " -> " + raw[j].name;
        if (j == at) break;
      }
      p.Fail(raw[at].table, "joint '" + raw[at].name + "'", "parent cycle: " + cycle + " (child -> parent)");
    }
  }

  for (int i : order) {
    const RawJoint& r = raw[i];
    const std::string where = "joint '" + r.name + "'";
    const toml::table& t = *r.table;
    Joint joint;
    joint.name = r.name;
    joint.parent = r.parent == "world" ? -1 : placed_index[r.parent];
    joint.offset_cm = p.Vec3(*p.Require(t, where, "offset_cm"), where, "offset_cm");
    joint.rest_rotation.setIdentity();
    if (const toml::node* rot = t.get("rotation_zyx_deg")) {
      const Eigen::Vector3d zyx = p.Vec3(*rot, where, "rotation_zyx_deg") * kRadPerDeg;
      joint.rest_rotation = RotationZyx(zyx[0], zyx[1], zyx[2]);
      joint.rest_is_identity = zyx.isZero(0.0);
    }
    model.joints_.push_back(std::move(joint));
    AddDofs(&model, t, p, where, model.num_joints() - 1);
  }

  const int n = model.num_dofs();
  model.lower_.resize(n);
  model.upper_.resize(n);
  model.angular_mask_.resize(n);
  model.wrap_mask_.resize(n);
  for (int d = 0; d < n; ++d) {
    const Dof& dof = model.dofs_[d];
    for (int e = 0; e < d; ++e) {
      if (model.dofs_[e].name == dof.name) {
        p.Fail(raw[raw_index[model.joints_[dof.joint].name]].table, "joint '" + model.joints_[dof.joint].name + "'",
               "DOF name \"" + dof.name + "\" clashes with a DOF of joint '" +
                   model.joints_[model.dofs_[e].joint].name + "'");
      }
    }
    model.dof_names_.push_back(dof.name);
    model.lower_[d] = dof.lower;
    model.upper_[d] = dof.upper;
    model.angular_mask_[d] = dof.kind == DofKind::kRotation;
    model.wrap_mask_[d] = dof.wraps;
  }

  model.chain_dofs_.resize(model.num_joints());
  for (int j = 0; j < model.num_joints(); ++j) {
    const Joint& joint = model.joints_[j];
    if (joint.parent >= 0) model.chain_dofs_[j] = model.chain_dofs_[joint.parent];
    for (int d = 0; d < joint.num_dofs; ++d) model.chain_dofs_[j].push_back(joint.first_dof + d);
  }

  const toml::array* tips = OptionalArrayOfTables(p, root, "fingertip");
  if (tips == nullptr) p.Fail(&root, "", "no [[fingertip]] tables (expected one per finger: thumb, index, middle, ring, little)");
  std::array<bool, kNumFingers> have{};
  for (std::size_t i = 0; i < tips->size(); ++i) {
    const toml::table& t = *tips->get(i)->as_table();
    const std::string where = fmt::format("fingertip #{}", i + 1);
    Site site = ParseSite(model, t, p, where, "finger");
    int f = -1;
    for (int k = 0; k < kNumFingers; ++k) {
      if (site.name == FingerName(static_cast<Finger>(k))) f = k;
    }
    if (f < 0) {
      p.Fail(t.get("finger"), where,
             "'finger': expected one of thumb, index, middle, ring, little, got \"" + site.name + "\"");
    }
    if (have[f]) p.Fail(&t, where, "a second fingertip for finger \"" + site.name + "\"");
    have[f] = true;
    model.fingertips_[f] = std::move(site);
  }
  for (int k = 0; k < kNumFingers; ++k) {
    if (!have[k]) {
      p.Fail(tips, "", "no [[fingertip]] for finger \"" + std::string(FingerName(static_cast<Finger>(k))) + "\"");
    }
  }

  if (const toml::array* markers = OptionalArrayOfTables(p, root, "marker")) {
    for (std::size_t i = 0; i < markers->size(); ++i) {
      const toml::table& t = *markers->get(i)->as_table();
      Site site = ParseSite(model, t, p, fmt::format("marker #{}", i + 1), "name");
      if (model.FindMarker(site.name) >= 0) p.Fail(&t, "marker '" + site.name + "'", "duplicate marker name");
      model.markers_.push_back(std::move(site));
    }
  }
  return model;
}

HandModel HandModel::FromToml(const std::filesystem::path& path) {
  return FromTomlString(ReadFile(path), path.string());
}

HandModel HandModel::FromTomlString(std::string_view toml_text, std::string_view source_name) {
  const Parser parser{std::string(source_name)};
  toml::table root;
  try {
    root = toml::parse(toml_text, source_name);
  } catch (const toml::parse_error& e) {
    throw ConfigError(fmt::format("{}:{}:{}: TOML syntax error: {}", source_name, e.source().begin.line,
                                  e.source().begin.column, e.description()));
  }
  return HandModelBuilder::Build(root, parser);
}

namespace {
template <typename Range>
int FindByName(const Range& range, std::string_view name) {
  for (int i = 0; i < static_cast<int>(range.size()); ++i) {
    if (range[i].name == name) return i;
  }
  return -1;
}
}  // namespace

int HandModel::FindJoint(std::string_view name) const { return FindByName(joints_, name); }
int HandModel::FindDof(std::string_view name) const { return FindByName(dofs_, name); }
int HandModel::FindMarker(std::string_view name) const { return FindByName(markers_, name); }

int HandModel::JointIndex(std::string_view name) const {
  const int i = FindJoint(name);
  if (i < 0) throw ConfigError(fmt::format("hand model '{}': no joint named \"{}\"", name_, name));
  return i;
}
int HandModel::DofIndex(std::string_view name) const {
  const int i = FindDof(name);
  if (i < 0) throw ConfigError(fmt::format("hand model '{}': no DOF named \"{}\"", name_, name));
  return i;
}
int HandModel::MarkerIndex(std::string_view name) const {
  const int i = FindMarker(name);
  if (i < 0) throw ConfigError(fmt::format("hand model '{}': no marker named \"{}\"", name_, name));
  return i;
}

Pose HandModel::NeutralPose() const {
  Pose q = Pose::Zero(num_dofs());
  ClampToLimits(q);
  return q;
}

void HandModel::CheckSize(std::string_view caller, Eigen::Index size) const {
  if (size != num_dofs()) {
    throw InputError::At(std::string(caller), "hand model '" + name_ + "'", std::to_string(num_dofs()) + " DOF values",
                         std::to_string(size));
  }
}

void HandModel::ClampToLimits(Eigen::Ref<Eigen::VectorXd> q) const {
  CheckSize("ClampToLimits", q.size());
  for (int d = 0; d < num_dofs(); ++d) {
    if (wrap_mask_[d]) {
      q[d] = WrapAngleRad(q[d]);
    } else {
      q[d] = std::min(std::max(q[d], lower_[d]), upper_[d]);
    }
  }
}

bool HandModel::IsWithinLimits(const Eigen::Ref<const Eigen::VectorXd>& q, double tolerance) const {
  if (q.size() != num_dofs()) return false;
  for (int d = 0; d < num_dofs(); ++d) {
    if (!std::isfinite(q[d])) return false;
    if (wrap_mask_[d]) continue;
    if (q[d] < lower_[d] - tolerance || q[d] > upper_[d] + tolerance) return false;
  }
  return true;
}

Pose HandModel::RandomPose(Rng* rng) const {
  Pose q(num_dofs());
  for (int d = 0; d < num_dofs(); ++d) q[d] = lower_[d] == upper_[d] ? lower_[d] : rng->Uniform(lower_[d], upper_[d]);
  return q;
}

Eigen::VectorXd HandModel::ToDegrees(const Eigen::Ref<const Eigen::VectorXd>& q) const {
  CheckSize("ToDegrees", q.size());
  Eigen::VectorXd out = q;
  for (int d = 0; d < num_dofs(); ++d) {
    if (angular_mask_[d]) out[d] *= kDegPerRad;
  }
  return out;
}

Pose HandModel::FromDegrees(const Eigen::Ref<const Eigen::VectorXd>& q_deg) const {
  CheckSize("FromDegrees", q_deg.size());
  Pose out = q_deg;
  for (int d = 0; d < num_dofs(); ++d) {
    if (angular_mask_[d]) out[d] *= kRadPerDeg;
  }
  return out;
}

}  // namespace handpose::kinematics
