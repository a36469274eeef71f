// Tobii Pro Glasses 2 livedata.json[.gz]: one JSON object per line, each with
// ts (µs, head-unit clock) and s (status, 0 = valid). Gaze packets share a
// gidx: gp (2-D gaze, normalised video coordinates, top-left origin), gp3
// (3-D point, mm), and per eye gd (direction), pc (pupil centre), pd (diameter).
// vts packets pair a ts with a scene-video time (µs) for synchronisation.
#include <fmt/format.h>
#include <zlib.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <nlohmann/json.hpp>

#include "gaze_internal.hpp"
#include "handpose/core/text_fields.hpp"
#include "handpose/core/atomic_file.hpp"
#include "handpose/core/error.hpp"
#include "handpose/core/logging.hpp"
#include "handpose/eyetracking/gaze.hpp"
#include "handpose/core/input_limits.hpp"

namespace handpose::io {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

// Whole decompressed file; a plain (uncompressed) file is read unchanged by
// zlib. A truncated or corrupt stream is an InputError, not a short read.
std::string ReadMaybeGzip(const fs::path& path) {
  std::error_code ec;
  if (fs::is_directory(path, ec)) throw IoError(fmt::format("{}: is a directory, expected a file", path.string()));
  if (!fs::is_regular_file(path, ec)) throw IoError(fmt::format("{}: no such file", path.string()));
  gzFile f = gzopen(path.c_str(), "rb");
  if (f == nullptr) throw IoError(fmt::format("{}: cannot open", path.string()));
  std::string out;
  char buf[1 << 16];
  int n = 0;
  // A gzip stream inflates up to ~1000x: bound the result, not only the file (a
  // Glasses 2 recording writes ~0.1 MB/s of livedata, so the limit is ~3 hours).
  constexpr std::size_t kMaxDecompressedBytes = std::size_t{1} << 30;
  while ((n = gzread(f, buf, sizeof(buf))) > 0) {
    out.append(buf, static_cast<std::size_t>(n));
    if (out.size() > kMaxDecompressedBytes) {
      gzclose(f);
      throw InputError::At(path.string(), "", "at most 1 GiB of (decompressed) livedata (docs/gaze-formats.md)",
                           fmt::format("more than {} bytes", kMaxDecompressedBytes));
    }
  }
  int err = Z_OK;
  const char* msg = gzerror(f, &err);
  const std::string message = msg ? msg : "";
  const int close_rc = gzclose(f);
  if (n < 0 || (err != Z_OK && err != Z_STREAM_END) || close_rc != Z_OK) {
    throw InputError::At(path.string(), fmt::format("after {} decompressed bytes", out.size()),
                         "a complete gzip stream", message.empty() ? "a read error" : message);
  }
  return out;
}

json ReadJsonFile(const fs::path& path) {
  return input::ParseJson(ReadFile(path), path.string(), "", "valid JSON");
}

struct Pending {
  std::size_t line = 0;
  double time_s = 0;
  bool has_gp = false;
  GazeSample sample;
  Eigen::Vector3d dir_sum = Eigen::Vector3d::Zero();
  int dir_count = 0;
};

Eigen::Vector3d Vec3(const json& v, const std::string& file, std::size_t line, const char* key) {
  if (!v.is_array() || v.size() != 3 || !v[0].is_number() || !v[1].is_number() || !v[2].is_number()) {
    throw InputError::At(file, text::LineLabel(line), fmt::format("'{}' as an array of 3 numbers", key), input::QuoteJson(v));
  }
  return {v[0].get<double>(), v[1].get<double>(), v[2].get<double>()};
}

double SnapRate(double hz) {
  for (const double nominal : {50.0, 100.0}) {
    if (std::abs(hz - nominal) <= 0.1 * nominal) return nominal;
  }
  return 0;
}

}  // namespace

GazeRecording ReadTobiiLivedata(const fs::path& path, const GazeReadOptions& options) {
  const std::string file = path.string();
  const std::vector<std::string> lines = text::SplitLines(ReadMaybeGzip(path));

  GazeRecording rec;
  rec.format = GazeFormat::kTobiiLivedata;
  rec.source = path;
  rec.clock.name = "tobii";
  rec.clock.origin = "Tobii Glasses 2 head-unit clock (livedata 'ts', µs, converted to s)";
  rec.frame_size = options.frame_size;

  std::map<std::int64_t, Pending> by_gidx;
  std::size_t packets_without_gp = 0, other_packets = 0;
  for (std::size_t line = 0; line < lines.size(); ++line) {
    if (text::TrimView(lines[line]).empty()) continue;
    json o = input::ParseJson(lines[line], file, text::LineLabel(line), "one JSON object per line");
    if (!o.is_object() || !o.contains("ts") || !o["ts"].is_number_integer() || !o.contains("s") ||
        !o["s"].is_number_integer()) {
      throw InputError::At(file, text::LineLabel(line), "an object with integer 'ts' and 's'",
                           input::Quote(lines[line]));
    }
    const std::int64_t ts = o["ts"].get<std::int64_t>();
    const bool ok = o["s"].get<std::int64_t>() == 0;
    if (o.contains("vts")) {
      if (!o["vts"].is_number_integer()) {
        throw InputError::At(file, text::LineLabel(line), "an integer 'vts'", input::QuoteJson(o["vts"]));
      }
      rec.video_sync.push_back({static_cast<double>(ts) * 1e-6, static_cast<double>(o["vts"].get<std::int64_t>()) * 1e-6});
      continue;
    }
    const bool gaze_packet = o.contains("gp") || o.contains("gp3") || o.contains("gd") || o.contains("pc") ||
                             o.contains("pd");
    if (!gaze_packet) {
      ++other_packets;
      continue;
    }
    // Old firmware has no gidx; the timestamp then identifies the sample.
    std::int64_t key = ts;
    if (o.contains("gidx")) {
      if (!o["gidx"].is_number_integer()) {
        throw InputError::At(file, text::LineLabel(line), "an integer 'gidx'", input::QuoteJson(o["gidx"]));
      }
      key = o["gidx"].get<std::int64_t>();
    }
    Pending& p = by_gidx[key];
    if (o.contains("gp")) {
      const json& v = o["gp"];
      if (!v.is_array() || v.size() != 2 || !v[0].is_number() || !v[1].is_number()) {
        throw InputError::At(file, text::LineLabel(line), "'gp' as an array of 2 numbers", input::QuoteJson(v));
      }
      if (p.has_gp) {
        throw InputError::At(file, text::LineLabel(line), fmt::format("one gp packet per gidx {}", key),
                             fmt::format("a second one (first at {})", text::LineLabel(p.line)));
      }
      p.has_gp = true;
      p.line = line;
      p.time_s = static_cast<double>(ts) * 1e-6;
      p.sample.valid = ok;
      p.sample.confidence = ok ? 1.0 : 0.0;
      if (ok) p.sample.position_norm = Eigen::Vector2d(v[0].get<double>(), v[1].get<double>());
      p.sample.frame_index = o.contains("gidx") ? key : -1;
    }
    if (o.contains("gp3") && ok) p.sample.point_3d_mm = Vec3(o["gp3"], file, line, "gp3");
    if (o.contains("gd") && ok) {
      const Eigen::Vector3d d = Vec3(o["gd"], file, line, "gd");
      if (d.norm() > 0) {
        p.dir_sum += d.normalized();
        ++p.dir_count;
      }
    }
  }

  std::vector<std::string> labels;
  for (auto& [key, p] : by_gidx) {
    if (!p.has_gp) {
      ++packets_without_gp;
      continue;
    }
    p.sample.time_s = p.time_s;
    p.sample.eye = GazeEye::kBinocular;
    if (p.dir_count > 0 && p.dir_sum.norm() > 0) p.sample.direction = p.dir_sum.normalized();
    rec.samples.push_back(std::move(p.sample));
    labels.push_back(fmt::format("gidx {} ({})", key, text::LineLabel(p.line)));
  }
  if (packets_without_gp > 0) {
    rec.repair_log.push_back(fmt::format("{} gaze indices had eye data but no gp packet; skipped", packets_without_gp));
  }
  std::sort(rec.video_sync.begin(), rec.video_sync.end(),
            [](const VideoSyncPoint& a, const VideoSyncPoint& b) { return a.time_s < b.time_s; });

  if (rec.samples.empty()) throw InputError::At(file, "", "at least one gp (gaze position) packet", "none");
  gaze_detail::Finalise(rec, std::move(labels), options);

  const double dt = gaze_detail::MedianIntervalS(rec.samples);
  const double detected_hz = SnapRate(dt > 0 ? 1.0 / dt : 0);
  if (detected_hz == 0) {
    throw InputError::At(file, "", "a 50 Hz or 100 Hz gaze stream (Tobii Glasses 2)",
                         fmt::format("a median interval of {:.2f} ms", dt * 1e3));
  }
  rec.nominal_rate_hz = detected_hz;

  // Metadata: counts and duration of the recording, to check the rate against.
  const auto find = [&](const char* leaf) {
    return options.metadata_dir.empty() ? gaze_detail::FindMetadata(path.parent_path(), leaf)
                                        : gaze_detail::FindMetadata(options.metadata_dir, leaf);
  };
  const fs::path rec_json = find("recording.json");
  const fs::path seg_json = find("segment.json");
  const fs::path sys_json = find("sysinfo.json");
  if (!sys_json.empty()) {
    const json s = ReadJsonFile(sys_json);
    if (s.contains("hu_serial") && s["hu_serial"].is_string()) {
      rec.clock.origin += fmt::format("; head unit {}", s["hu_serial"].get<std::string>());
    }
  }
  if (!rec_json.empty()) {
    const json r = ReadJsonFile(rec_json);
    const auto int_key = [&](const char* key) -> std::optional<std::int64_t> {
      if (!r.contains(key)) return std::nullopt;
      if (!r[key].is_number_integer()) throw InputError::At(rec_json.string(), key, "an integer", input::QuoteJson(r[key]));
      return r[key].get<std::int64_t>();
    };
    const auto samples = int_key("rec_et_samples");
    const auto valid = int_key("rec_et_valid_samples");
    const auto segments = int_key("rec_segments");
    if (segments && *segments == 1) {
      if (samples && *samples != static_cast<std::int64_t>(rec.samples.size())) {
        rec.repair_log.push_back(fmt::format("recording.json rec_et_samples = {} but the file holds {} gaze samples",
                                             *samples, rec.samples.size()));
      }
      if (valid && *valid != static_cast<std::int64_t>(rec.num_valid())) {
        rec.repair_log.push_back(fmt::format("recording.json rec_et_valid_samples = {} but {} samples are valid",
                                             *valid, rec.num_valid()));
      }
      if (samples && !seg_json.empty()) {
        const json sg = ReadJsonFile(seg_json);
        if (sg.contains("seg_length_us") && sg["seg_length_us"].is_number() && sg["seg_length_us"].get<double>() > 0) {
          const double implied_hz = static_cast<double>(*samples) / (sg["seg_length_us"].get<double>() * 1e-6);
          const double implied = SnapRate(implied_hz);
          if (implied != detected_hz) {
            throw InputError::At(file, "",
                                 fmt::format("a gaze rate matching the metadata ({} samples in {:.2f} s = {:.1f} Hz, "
                                             "from {} and {})",
                                             *samples, sg["seg_length_us"].get<double>() * 1e-6, implied_hz,
                                             rec_json.string(), seg_json.string()),
                                 fmt::format("{} Hz from the sample intervals", detected_hz));
          }
        }
      }
    }
  }
  LogDebug("{}: {} non-gaze packets (IMU, pts, events) ignored", file, other_packets);
  return rec;
}

}  // namespace handpose::io
