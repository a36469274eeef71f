#include "handpose/core/input_limits.hpp"
#include "handpose/core/config_keys.hpp"
#include "handpose/sync/descriptor.hpp"

#include <algorithm>
#include <cmath>
#include <initializer_list>
#include <system_error>

#include <fmt/format.h>
#include <toml++/toml.h>

#include "handpose/core/atomic_file.hpp"
#include "handpose/core/config_dir.hpp"
#include "handpose/core/error.hpp"


namespace handpose::sync {
namespace {

namespace fs = std::filesystem;

class Reader {
 public:
  explicit Reader(std::string source) : source_(std::move(source)) {}

  void CheckKeys(const toml::table& t, std::string_view table, std::initializer_list<std::string_view> known) const {
    RejectUnknownKeys(t, std::vector<std::string>(known.begin(), known.end()),
                      table.empty() ? source_ : fmt::format("{}: [{}]", source_, table));
  }
  [[noreturn]] void Fail(std::string_view key, std::string_view expected, const toml::node* node) const {
    std::string got = "nothing";
    if (node != nullptr) {
      got = node->is_string() ? "a string" : node->is_number() ? "a number" : node->is_boolean() ? "a boolean"
          : node->is_array() ? "an array" : node->is_table() ? "a table" : "a date/time";
    }
    if (node != nullptr) got += fmt::format(" (line {})", node->source().begin.line);
    throw ConfigError(fmt::format("{}: {}: expected {}, got {}", source_, key, expected, got));
  }
  std::string String(const toml::table& t, std::string_view key, std::string_view where, bool required,
                     std::string fallback = "") const {
    const toml::node* n = t.get(key);
    if (n == nullptr) {
      if (required) Fail(fmt::format("{}{}", where, key), "a string", nullptr);
      return fallback;
    }
    if (!n->is_string()) Fail(fmt::format("{}{}", where, key), "a string", n);
    return std::string(*n->value<std::string>());
  }
  double Number(const toml::table& t, std::string_view key, std::string_view where, double fallback) const {
    const toml::node* n = t.get(key);
    if (n == nullptr) return fallback;
    if (!n->is_number()) Fail(fmt::format("{}{}", where, key), "a number", n);
    return *n->value<double>();
  }
  bool Bool(const toml::table& t, std::string_view key, std::string_view where, bool fallback) const {
    const toml::node* n = t.get(key);
    if (n == nullptr) return fallback;
    if (!n->is_boolean()) Fail(fmt::format("{}{}", where, key), "true or false", n);
    return *n->value<bool>();
  }
  const toml::table* Table(const toml::table& t, std::string_view key, bool required) const {
    const toml::node* n = t.get(key);
    if (n == nullptr) {
      if (required) throw ConfigError(fmt::format("{}: [{}]: missing table", source_, key));
      return nullptr;
    }
    if (!n->is_table()) Fail(key, "a table", n);
    return n->as_table();
  }
  std::array<double, 3> Triple(const toml::table& t, std::string_view key, std::string_view where) const {
    const toml::node* n = t.get(key);
    const toml::array* a = n == nullptr ? nullptr : n->as_array();
    std::array<double, 3> out{};
    if (a == nullptr || a->size() != 3) Fail(fmt::format("{}{}", where, key), "an array of 3 numbers", n);
    for (std::size_t i = 0; i < 3; ++i) {
      if (!(*a)[i].is_number()) Fail(fmt::format("{}{}", where, key), "an array of 3 numbers", n);
      out[i] = *(*a)[i].value<double>();
    }
    return out;
  }
  const std::string& source() const { return source_; }

 private:
  std::string source_;
};

}  // namespace

fs::path ResolveHandModel(const std::string& name, const fs::path& base_dir) {
  std::error_code ec;
  const fs::path as_path(name);
  if (as_path.is_absolute() && fs::exists(as_path, ec)) return as_path;
  if (!as_path.is_absolute() && fs::exists(base_dir / as_path, ec)) return base_dir / as_path;
  const fs::path shipped = ShippedConfigDir() / "hand" / (name + ".toml");
  if (fs::exists(shipped, ec)) return shipped;
  return {};
}

SessionDescriptor ReadSessionDescriptor(const fs::path& path) {
  std::error_code ec;
  SessionDescriptor d;
  d.descriptor_path = fs::is_directory(path, ec) ? path / "session.toml" : path;
  if (!fs::exists(d.descriptor_path, ec))
    throw IoError(fmt::format("{}: session descriptor not found (expected a session folder with a session.toml, "
                              "or the session.toml itself)",
                              d.descriptor_path.string()));
  d.text = ReadFile(d.descriptor_path);
  const fs::path base = d.descriptor_path.parent_path();
  const Reader r(d.descriptor_path.string());

  toml::table doc;
  try {
    doc = toml::parse(d.text, d.descriptor_path.string());
  } catch (const toml::parse_error& e) {
    throw ConfigError(fmt::format("{}: line {}: {}", r.source(), e.source().begin.line, e.description()));
  }
  r.CheckKeys(doc, "", {"format", "format_version", "name", "subject", "hand", "mocap", "touch", "device", "tablet", "sync", "trials"});
  const std::string format = r.String(doc, "format", "", true);
  if (format != "handpose.session-descriptor")
    throw ConfigError(fmt::format("{}: format: expected \"handpose.session-descriptor\", got {}", r.source(), input::Quote(format)));
  const double version = r.Number(doc, "format_version", "", -1.0);
  if (version != 1.0)
    throw ConfigError(fmt::format("{}: format_version: expected 1, got {}", r.source(),
                                  version < 0 ? std::string("nothing") : fmt::format("{}", version)));
  d.name = r.String(doc, "name", "", false, base.filename().string());
  d.subject = r.String(doc, "subject", "", false);
  d.hand = r.String(doc, "hand", "", false, "right");
  if (d.hand != "right" && d.hand != "left")
    throw ConfigError(fmt::format("{}: hand: expected \"right\" or \"left\", got {}", r.source(), input::Quote(d.hand)));

  const toml::table& mocap = *r.Table(doc, "mocap", true);
  r.CheckKeys(mocap, "mocap", {"file", "hand_model", "marker_prefix", "pose_source", "marker_map"});
  d.mocap_file = base / r.String(mocap, "file", "mocap.", true);
  d.hand_model = r.String(mocap, "hand_model", "mocap.", false, "default-48dof");
  d.marker_prefix = r.String(mocap, "marker_prefix", "mocap.", false);
  const std::string source = r.String(mocap, "pose_source", "mocap.", false, "auto");
  if (source == "auto") d.pose_source = PoseSource::kAuto;
  else if (source == "model_outputs") d.pose_source = PoseSource::kModelOutputs;
  else if (source == "markers") d.pose_source = PoseSource::kMarkers;
  else
    throw ConfigError(fmt::format("{}: mocap.pose_source: expected \"auto\", \"model_outputs\" or \"markers\", got {}",
                                  r.source(), input::Quote(source)));
  if (const toml::table* map = r.Table(mocap, "marker_map", false)) {
    for (const auto& [key, value] : *map) {
      if (!value.is_string()) r.Fail(fmt::format("mocap.marker_map.\"{}\"", key.str()), "a string (a marker site)", &value);
      d.marker_map[std::string(key.str())] = *value.value<std::string>();
    }
  }

  const toml::table& touch = *r.Table(doc, "touch", true);
  r.CheckKeys(touch, "touch", {"file", "units"});
  d.touch_file = base / r.String(touch, "file", "touch.", true);
  if (touch.get("units") != nullptr) {
    const std::string units = r.String(touch, "units", "touch.", true);
    try {
      d.touch_units = io::ParseTouchUnits(units);
    } catch (const Error&) {
      throw ConfigError(fmt::format("{}: touch.units: expected \"px\", \"in\" or \"normalized\", got {}", r.source(), input::Quote(units)));
    }
  }
  d.device = io::ParseDeviceGeometry(d.text, "device", r.source());

  if (const toml::table* tablet = r.Table(doc, "tablet", false)) {
    r.CheckKeys(*tablet, "tablet", {"corner_markers", "mocap_from_tablet_rotation_zyx_deg", "mocap_from_tablet_translation_mm"});
    TabletPoseSpec spec;
    if (const toml::node* n = tablet->get("corner_markers")) {
      const toml::array* a = n->as_array();
      if (a == nullptr || a->size() != 3) r.Fail("tablet.corner_markers", "an array of 3 marker labels", n);
      for (const auto& e : *a) {
        if (!e.is_string()) r.Fail("tablet.corner_markers", "an array of 3 marker labels", n);
        spec.corner_markers.push_back(*e.value<std::string>());
      }
    }
    const bool has_rot = tablet->get("mocap_from_tablet_rotation_zyx_deg") != nullptr;
    const bool has_tr = tablet->get("mocap_from_tablet_translation_mm") != nullptr;
    if (has_rot != has_tr)
      throw ConfigError(fmt::format("{}: [tablet]: give both mocap_from_tablet_rotation_zyx_deg and "
                                    "mocap_from_tablet_translation_mm, or neither",
                                    r.source()));
    if (has_rot) {
      spec.rotation_zyx_deg = r.Triple(*tablet, "mocap_from_tablet_rotation_zyx_deg", "tablet.");
      spec.translation_mm = r.Triple(*tablet, "mocap_from_tablet_translation_mm", "tablet.");
    }
    if (has_rot == !spec.corner_markers.empty())
      throw ConfigError(fmt::format("{}: [tablet]: expected either corner_markers or the mocap_from_tablet "
                                    "rotation and translation",
                                    r.source()));
    d.tablet = spec;
  }

  if (const toml::table* s = r.Table(doc, "sync", false)) {
    r.CheckKeys(*s, "sync", {"max_offset_s", "contact_height_mm", "min_overlap_s", "fit_drift", "trial_gap_s"});
    d.sync.max_offset_s = r.Number(*s, "max_offset_s", "sync.", d.sync.max_offset_s);
    d.sync.contact_height_mm = r.Number(*s, "contact_height_mm", "sync.", d.sync.contact_height_mm);
    d.sync.min_overlap_s = r.Number(*s, "min_overlap_s", "sync.", d.sync.min_overlap_s);
    d.sync.fit_drift = r.Bool(*s, "fit_drift", "sync.", d.sync.fit_drift);
    d.sync.trial_gap_s = r.Number(*s, "trial_gap_s", "sync.", d.sync.trial_gap_s);
    auto positive = [&](double v, const char* key) {
      if (!(v > 0.0) || !std::isfinite(v))
        throw ConfigError(fmt::format("{}: sync.{}: expected a positive number, got {}", r.source(), key, v));
    };
    positive(d.sync.max_offset_s, "max_offset_s");
    positive(d.sync.contact_height_mm, "contact_height_mm");
    positive(d.sync.min_overlap_s, "min_overlap_s");
    positive(d.sync.trial_gap_s, "trial_gap_s");
  }

  if (const toml::node* n = doc.get("trials")) {
    const toml::array* a = n->as_array();
    if (a == nullptr || !a->is_array_of_tables()) r.Fail("trials", "an array of tables ([[trials]])", n);
    for (std::size_t k = 0; k < a->size(); ++k) {
      const toml::table& t = *(*a)[k].as_table();
      const std::string where = fmt::format("trials[{}].", k);
      r.CheckKeys(t, fmt::format("trials[{}]", k), {"name", "begin_s", "end_s"});
      TrialSpec spec;
      spec.name = r.String(t, "name", where, false, fmt::format("trial{}", k + 1));
      if (t.get("begin_s") == nullptr || t.get("end_s") == nullptr) r.Fail(where + "begin_s/end_s", "two numbers", nullptr);
      spec.begin_s = r.Number(t, "begin_s", where, 0.0);
      spec.end_s = r.Number(t, "end_s", where, 0.0);
      if (!std::isfinite(spec.begin_s) || !std::isfinite(spec.end_s) || !(spec.end_s > spec.begin_s))
        throw ConfigError(fmt::format("{}: {}: expected finite begin_s < end_s (mocap clock, s), got {} .. {}", r.source(),
                                      where.substr(0, where.size() - 1), spec.begin_s, spec.end_s));
      d.trials.push_back(spec);
    }
    std::stable_sort(d.trials.begin(), d.trials.end(),
                     [](const TrialSpec& x, const TrialSpec& y) { return x.begin_s < y.begin_s; });
    for (std::size_t k = 1; k < d.trials.size(); ++k)
      if (d.trials[k].begin_s < d.trials[k - 1].end_s)
        throw ConfigError(fmt::format("{}: trials: \"{}\" ({} .. {} s) overlaps \"{}\" ({} .. {} s); trials must not overlap",
                                      r.source(), d.trials[k].name, d.trials[k].begin_s, d.trials[k].end_s,
                                      d.trials[k - 1].name, d.trials[k - 1].begin_s, d.trials[k - 1].end_s));
  }

  d.hand_model_path = ResolveHandModel(d.hand_model, base);
  std::vector<std::string> missing;
  if (!fs::exists(d.mocap_file, ec)) missing.push_back(fmt::format("mocap.file = {}", input::Quote(d.mocap_file.string())));
  if (!fs::exists(d.touch_file, ec)) missing.push_back(fmt::format("touch.file = {}", input::Quote(d.touch_file.string())));
  if (d.hand_model_path.empty())
    missing.push_back(fmt::format("mocap.hand_model = {} (neither a file nor a name in {}/hand)", input::Quote(d.hand_model),
                                  ShippedConfigDir().string()));
  if (!missing.empty()) {
    std::string list;
    for (const auto& m : missing) list += (list.empty() ? "" : "; ") + m;
    throw InputError::At(r.source(), "listed files", "existing files", "missing: " + list);
  }
  return d;
}

}  // namespace handpose::sync
