#include "handpose/mocap/leap.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>

#include "handpose/core/text_fields.hpp"
#include "handpose/core/atomic_file.hpp"
#include "handpose/core/error.hpp"
#include "handpose/core/input_limits.hpp"

namespace handpose::io {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

struct Ctx {
  std::string file;
  std::string record;  // "line 12" or "frame 3"
};

// [x,y,z] (playback) or {"x":..,"y":..,"z":..} (web visualizer); null -> nullopt.
std::optional<Eigen::Vector3d> Vec(const json& parent, const char* key, const Ctx& c) {
  if (!parent.contains(key) || parent[key].is_null()) return std::nullopt;
  const json& v = parent[key];
  Eigen::Vector3d out;
  if (v.is_array() && v.size() == 3 && v[0].is_number() && v[1].is_number() && v[2].is_number()) {
    out = {v[0].get<double>(), v[1].get<double>(), v[2].get<double>()};
  } else if (v.is_object() && v.contains("x") && v.contains("y") && v.contains("z") && v["x"].is_number() &&
             v["y"].is_number() && v["z"].is_number()) {
    out = {v["x"].get<double>(), v["y"].get<double>(), v["z"].get<double>()};
  } else {
    throw InputError::At(c.file, c.record, fmt::format("'{}' as [x,y,z] or {{x,y,z}} numbers", key),
                         input::QuoteJson(v));
  }
  if (!out.allFinite()) throw InputError::At(c.file, c.record, fmt::format("finite '{}'", key), input::QuoteJson(v));
  return out;
}

std::optional<Eigen::Vector3d> UnitVec(const json& parent, const char* key, const Ctx& c) {
  auto v = Vec(parent, key, c);
  if (!v) return v;
  const double n = v->norm();
  if (!(n > 1e-9)) throw InputError::At(c.file, c.record, fmt::format("a non-zero '{}' direction", key), "zero");
  return *v / n;
}

std::int64_t Int(const json& parent, const char* key, const Ctx& c, bool required) {
  if (!parent.contains(key)) {
    if (required) throw InputError::At(c.file, c.record, fmt::format("an integer '{}'", key), "no such key");
    return 0;
  }
  const json& v = parent[key];
  if (v.is_number_integer()) return v.get<std::int64_t>();
  if (v.is_number_float()) {
    const double d = v.get<double>();
    if (const auto i = input::ToIntegral<std::int64_t>(d); i && d == std::floor(d)) return *i;
  }
  throw InputError::At(c.file, c.record, fmt::format("an integer '{}' (64-bit)", key), input::QuoteJson(v));
}

const json& Array(const json& parent, const char* key, const Ctx& c) {
  static const json kEmpty = json::array();
  if (!parent.contains(key) || parent[key].is_null()) return kEmpty;
  if (!parent[key].is_array()) throw InputError::At(c.file, c.record, fmt::format("'{}' as an array", key), input::QuoteJson(parent[key]));
  return parent[key];
}

void DeriveWrist(LeapHand& h) {
  if (h.wrist_mm || !h.palm_mm || !h.direction) return;
  const LeapFinger* middle = h.Finger(FingerType::kMiddle);
  if (!middle || !middle->mcp_mm) return;
  const double along = (*middle->mcp_mm - *h.palm_mm).dot(*h.direction);
  if (!(along > 0)) return;  // knuckle behind the palm centre: tracking garbage, do not invent
  h.wrist_mm = *h.palm_mm - along * *h.direction;
  h.wrist_derived = true;
}

// A frame's id and time (µs in both Leap formats); `what` names the expected object.
LeapFrame FrameHeader(const json& f, const Ctx& c, const char* what) {
  if (!f.is_object()) throw InputError::At(c.file, c.record, what, input::QuoteJson(f));
  LeapFrame frame;
  frame.id = Int(f, "id", c, false);
  if (!f.contains("timestamp") || !f["timestamp"].is_number()) {
    throw InputError::At(c.file, c.record, "a numeric 'timestamp' (µs)", f.contains("timestamp") ? input::QuoteJson(f["timestamp"]) : "none");
  }
  frame.time_s = f["timestamp"].get<double>() * 1e-6;
  return frame;
}

LeapFrame PlaybackFrame(const json& f, const Ctx& c) {
  LeapFrame frame = FrameHeader(f, c, "a frame object");
  for (const json& hj : Array(f, "hands", c)) {
    if (!hj.is_object()) throw InputError::At(c.file, c.record, "hand objects", input::QuoteJson(hj));
    LeapHand h;
    h.id = Int(hj, "id", c, true);
    if (hj.contains("type") && hj["type"].is_string()) {
      const auto t = hj["type"].get<std::string>();
      h.side = t == "left" ? HandSide::kLeft : t == "right" ? HandSide::kRight : HandSide::kUnknown;
    }
    h.palm_mm = Vec(hj, "palmPosition", c);
    h.palm_normal = UnitVec(hj, "palmNormal", c);
    h.direction = UnitVec(hj, "direction", c);
    h.wrist_mm = Vec(hj, "wrist", c);
    frame.hands.push_back(std::move(h));
  }
  for (const json& pj : Array(f, "pointables", c)) {
    if (!pj.is_object()) throw InputError::At(c.file, c.record, "pointable objects", input::QuoteJson(pj));
    if (pj.contains("tool") && pj["tool"].is_boolean() && pj["tool"].get<bool>()) continue;
    const std::int64_t hand_id = Int(pj, "handId", c, true);
    LeapFinger fi;
    fi.id = Int(pj, "id", c, false);
    const std::int64_t type = Int(pj, "type", c, false);
    fi.type = pj.contains("type") && type >= 0 && type <= 4 ? static_cast<FingerType>(type) : FingerType::kUnknown;
    const auto tip = Vec(pj, "tipPosition", c);
    if (!tip) throw InputError::At(c.file, c.record, "a 'tipPosition' on every finger", "none");
    fi.tip_mm = *tip;
    fi.dip_mm = Vec(pj, "dipPosition", c);
    fi.pip_mm = Vec(pj, "pipPosition", c);
    fi.mcp_mm = Vec(pj, "mcpPosition", c);
    fi.direction = UnitVec(pj, "direction", c);
    auto it = std::find_if(frame.hands.begin(), frame.hands.end(), [&](const LeapHand& h) { return h.id == hand_id; });
    if (it == frame.hands.end()) {
      throw InputError::At(c.file, c.record, "a pointable whose handId names a hand of the frame",
                           fmt::format("handId {}", hand_id));
    }
    it->fingers.push_back(std::move(fi));
  }
  for (auto& h : frame.hands) DeriveWrist(h);
  return frame;
}

LeapFrame WebVisualizerFrame(const json& f, const Ctx& c) {
  LeapFrame frame = FrameHeader(f, c, "a 'frame' object");
  for (const json& hj : Array(f, "hands", c)) {
    if (!hj.is_object()) throw InputError::At(c.file, c.record, "hand objects", input::QuoteJson(hj));
    LeapHand h;
    h.id = Int(hj, "id", c, false);
    if (hj.contains("palm") && !hj["palm"].is_null()) {
      h.palm_mm = Vec(hj["palm"], "position", c);
      h.direction = UnitVec(hj["palm"], "direction", c);
    }
    h.palm_normal = UnitVec(hj, "normal", c);
    for (const json& fj : Array(hj, "fingers", c)) {
      if (!fj.is_object()) throw InputError::At(c.file, c.record, "finger objects", input::QuoteJson(fj));
      if (fj.contains("isTool") && fj["isTool"].is_boolean() && fj["isTool"].get<bool>()) continue;
      LeapFinger fi;
      fi.id = Int(fj, "id", c, false);
      if (!fj.contains("tip") || !fj["tip"].is_object()) {
        throw InputError::At(c.file, c.record, "a 'tip' object on every finger", "none");
      }
      const auto tip = Vec(fj["tip"], "position", c);
      if (!tip) throw InputError::At(c.file, c.record, "a finger tip position", "null");
      fi.tip_mm = *tip;
      fi.direction = UnitVec(fj["tip"], "direction", c);
      h.fingers.push_back(std::move(fi));
    }
    frame.hands.push_back(std::move(h));
  }
  return frame;
}

void Account(LeapRecording& rec, const LeapFrame& f) {
  if (f.hands.empty()) ++rec.frames_without_hand;
  else if (f.missing()) ++rec.frames_without_palm;
}

void CheckOrder(const LeapRecording& rec, const LeapFrame& f, const std::string& record) {
  if (!rec.frames.empty() && f.time_s < rec.frames.back().time_s) {
    throw InputError::At(rec.source.string(), record,
                         fmt::format("timestamps that do not go backwards (previous frame at {:.6f} s)",
                                     rec.frames.back().time_s),
                         fmt::format("{:.6f} s", f.time_s));
  }
}

}  // namespace

const LeapFinger* LeapHand::Finger(FingerType type) const {
  for (const auto& f : fingers) {
    if (f.type == type) return &f;
  }
  return nullptr;
}

bool LeapFrame::missing() const {
  for (const auto& h : hands) {
    if (h.palm_mm) return false;
  }
  return true;
}

double LeapRecording::duration_s() const {
  return frames.size() < 2 ? 0.0 : frames.back().time_s - frames.front().time_s;
}

LeapRecording ReadLeapRecording(const fs::path& path) {
  const std::string file = path.string();
  const std::string text = ReadFile(path);
  const auto lines = text::SplitLines(text);
  LeapRecording rec;
  rec.source = path;

  // Line-delimited format: the first non-empty line is a complete object with "state".
  bool line_format = false;
  for (const auto& l : lines) {
    if (text::TrimView(l).empty()) continue;
    if (input::JsonNestingDepth(l, input::kMaxJsonNesting) > input::kMaxJsonNesting) break;
    const json first = json::parse(l, nullptr, /*allow_exceptions=*/false);
    line_format = first.is_object() && first.contains("state");
    break;
  }

  if (line_format) {
    rec.format = LeapFormat::kWebVisualizer;
    for (std::size_t i = 0; i < lines.size(); ++i) {
      if (text::TrimView(lines[i]).empty()) continue;
      const Ctx c{file, text::LineLabel(i)};
      const json o = input::ParseJson(lines[i], file, c.record, "one JSON object per line");
      if (!o.is_object() || !o.contains("state") || !o["state"].is_string()) {
        throw InputError::At(file, c.record, "an object with a 'state' string", input::Quote(lines[i]));
      }
      if (o["state"].get<std::string>() != "frame") {
        ++rec.non_frame_lines;
        continue;
      }
      if (!o.contains("frame")) throw InputError::At(file, c.record, "a 'frame' object", "none");
      LeapFrame f = WebVisualizerFrame(o["frame"], c);
      f.line = i + 1;
      CheckOrder(rec, f, c.record);
      Account(rec, f);
      rec.frames.push_back(std::move(f));
    }
    rec.repair_log.push_back(
        "old LeapWebVisualizer schema: fingers are not labelled and joints are absent, so no wrist and no "
        "24-D vector can be formed");
  } else {
    rec.format = LeapFormat::kPlayback;
    const json root =
        input::ParseJson(text, file, "", "a leapjs-playback JSON document or one JSON object per line");
    if (!root.is_object() || !root.contains("frames") || !root["frames"].is_array()) {
      throw InputError::At(file, "", "an object with a 'frames' array (leapjs-playback)",
                           root.is_object() ? "no 'frames' array" : "another JSON value");
    }
    if (root.contains("name") && root["name"].is_string()) rec.name = root["name"].get<std::string>();
    const json& frames = root["frames"];
    for (std::size_t i = 0; i < frames.size(); ++i) {
      const Ctx c{file, fmt::format("frame {}", i)};
      const json* fj = &frames[i];
      // brian.json wraps each frame in a one-element array; the packed
      // leapjs layout stores value arrays against a key list instead.
      if (fj->is_array()) {
        if (fj->size() != 1 || !(*fj)[0].is_object()) {
          throw InputError::At(file, c.record,
                               "a frame object or a one-element array holding one (the packed/compressed "
                               "leapjs-playback layout is not supported)",
                               input::QuoteJson(*fj));
        }
        fj = &(*fj)[0];
      }
      LeapFrame f = PlaybackFrame(*fj, c);
      f.line = i + 1;
      CheckOrder(rec, f, c.record);
      Account(rec, f);
      rec.frames.push_back(std::move(f));
    }
    std::size_t derived = 0;
    for (const auto& f : rec.frames) {
      for (const auto& h : f.hands) derived += h.wrist_derived;
    }
    if (derived > 0) {
      rec.repair_log.push_back(fmt::format("wrist derived from palm, direction and middle MCP for {} hands", derived));
    }
  }
  if (rec.frames.empty()) throw InputError::At(file, "", "at least one frame", "none");
  return rec;
}

std::optional<LeapHandVector> Leap24DVector(const LeapFrame& frame, const Leap24DOptions& options) {
  const HandSide prefer = options.prefer;
  const LeapHand* hand = nullptr;
  bool any_labelled = false;
  for (const auto& h : frame.hands) {
    any_labelled |= h.side != HandSide::kUnknown;
    if (h.side == prefer && h.palm_mm && !hand) hand = &h;
  }
  if (!hand && !any_labelled) {
    for (const auto& h : frame.hands) {
      if (h.palm_mm) {
        hand = &h;
        break;
      }
    }
  }
  if (!hand || !hand->palm_mm || !hand->palm_normal || !hand->wrist_mm) return std::nullopt;
  LeapHandVector v{};
  const auto put = [&](std::size_t at, const Eigen::Vector3d& p) {
    v[at] = p.x();
    v[at + 1] = p.y();
    v[at + 2] = p.z();
  };
  put(0, *hand->wrist_mm);
  put(3, *hand->palm_mm);
  put(6, *hand->palm_mm + options.normal_offset_mm * *hand->palm_normal);
  for (int t = 0; t < 5; ++t) {
    const LeapFinger* f = hand->Finger(static_cast<FingerType>(t));
    if (!f) return std::nullopt;
    put(9 + 3 * static_cast<std::size_t>(t), f->tip_mm);
  }
  return v;
}

}  // namespace handpose::io
