// TUIO 1.1 /tuio/2Dcur logs: SLIP framing, OSC bundle walking (messages are
// decoded by liblo), frame assembly from alive/set/fseq, debouncing, writer.
#include "handpose/touch/tuio.hpp"

#include <fmt/format.h>
#include <lo/lo.h>
#include <lo/lo_lowlevel.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <functional>
#include <map>
#include <memory>
#include <set>
#include <string>
#include <vector>

#include "handpose/core/atomic_file.hpp"
#include "handpose/core/error.hpp"
#include "handpose/core/input_limits.hpp"

namespace handpose::io {
namespace {

constexpr unsigned char kSlipEnd = 0xC0;
constexpr unsigned char kSlipEsc = 0xDB;
constexpr unsigned char kSlipEscEnd = 0xDC;
constexpr unsigned char kSlipEscEsc = 0xDD;
constexpr std::int64_t kNtpUnixOffsetS = 2208988800;  // 1900-01-01 to 1970-01-01
constexpr int kMaxBundleDepth = 8;

struct Packet {
  std::string bytes;
  std::size_t offset = 0;  // file offset of its first byte
};

std::string PacketRecord(std::size_t index, std::size_t offset) {
  return fmt::format("packet {} (byte offset {})", index, offset);
}

// --- SLIP (RFC 1055) ---------------------------------------------------------

std::vector<Packet> SlipDecode(const std::string& data, const std::string& file,
                               const TuioReadOptions& options, TouchRepairs& repairs) {
  std::vector<Packet> packets;
  if (data.empty()) throw InputError::At(file, "", "a SLIP-framed OSC log", "an empty file");
  if (data.find(static_cast<char>(kSlipEnd)) == std::string::npos)
    throw InputError::At(file, "", "SLIP END bytes (0xC0) framing OSC packets",
                         fmt::format("{} bytes without any 0xC0", data.size()));
  Packet cur;
  bool escape = false;
  for (std::size_t i = 0; i < data.size(); ++i) {
    const auto b = static_cast<unsigned char>(data[i]);
    if (cur.bytes.empty() && !escape) cur.offset = i;
    if (escape) {
      escape = false;
      if (b == kSlipEscEnd) {
        cur.bytes += static_cast<char>(kSlipEnd);
      } else if (b == kSlipEscEsc) {
        cur.bytes += static_cast<char>(kSlipEsc);
      } else {
        throw InputError::At(file,
                             fmt::format("{}, byte offset {}",
                                         PacketRecord(packets.size(), cur.offset), i),
                             "0xDC or 0xDD after the SLIP escape 0xDB",
                             fmt::format("0x{:02X}", b));
      }
    } else if (b == kSlipEnd) {
      if (!cur.bytes.empty()) packets.push_back(std::move(cur));
      cur = Packet{};
    } else if (b == kSlipEsc) {
      escape = true;
    } else {
      cur.bytes += static_cast<char>(b);
    }
  }
  if (!cur.bytes.empty() || escape) {
    const std::string record = PacketRecord(packets.size(), cur.offset);
    const std::string what =
        fmt::format("{} bytes after the last SLIP END (truncated recording)", cur.bytes.size());
    if (options.strict) throw InputError::At(file, record, "a packet closed by 0xC0", what);
    repairs.Add("tuio.truncated_tail_dropped", fmt::format("{}: {}: {}; dropped", file, record, what));
  }
  return packets;
}

void SlipAppend(std::string& out, const void* data, std::size_t size) {
  out += static_cast<char>(kSlipEnd);
  const auto* p = static_cast<const unsigned char*>(data);
  for (std::size_t i = 0; i < size; ++i) {
    if (p[i] == kSlipEnd) {
      out += static_cast<char>(kSlipEsc);
      out += static_cast<char>(kSlipEscEnd);
    } else if (p[i] == kSlipEsc) {
      out += static_cast<char>(kSlipEsc);
      out += static_cast<char>(kSlipEscEsc);
    } else {
      out += static_cast<char>(p[i]);
    }
  }
  out += static_cast<char>(kSlipEnd);
}

// --- OSC ---------------------------------------------------------------------

std::uint32_t ReadBe32(const char* p) {
  const auto* u = reinterpret_cast<const unsigned char*>(p);
  return (std::uint32_t{u[0]} << 24) | (std::uint32_t{u[1]} << 16) | (std::uint32_t{u[2]} << 8) |
         std::uint32_t{u[3]};
}

std::string LoErrorName(int code) {
  switch (code) {
    case LO_ENOPATH: return "no address pattern";
    case LO_ENOTYPE: return "no type tag string";
    case LO_EINVALIDPATH: return "invalid address pattern";
    case LO_EINVALIDTYPE: return "invalid type tag string";
    case LO_EBADTYPE: return "unknown type tag";
    case LO_ESIZE: return "size mismatch";
    case LO_EINVALIDARG: return "invalid argument";
    case LO_ETERM: return "unterminated string";
    case LO_EPAD: return "bad padding";
    default: return fmt::format("liblo error {}", code);
  }
}

// liblo's argv points into the 4-byte aligned message data, but lo_arg has
// 8-byte members, so reading through `->` is misaligned access: copy instead.
std::int32_t ArgInt32(const lo_arg* a) {
  std::int32_t v;
  std::memcpy(&v, static_cast<const void*>(a), sizeof v);
  return v;
}
float ArgFloat(const lo_arg* a) {
  float v;
  std::memcpy(&v, static_cast<const void*>(a), sizeof v);
  return v;
}
std::string ArgString(const lo_arg* a) { return reinterpret_cast<const char*>(a); }

struct TimeTag {
  std::uint32_t sec = 0;
  std::uint32_t frac = 0;
  bool usable() const { return !(sec == 0 && frac <= 1); }  // 0 and 1 mean "immediately"
};

struct MessageFree {
  void operator()(lo_message m) const { lo_message_free(m); }
};
using MessagePtr = std::unique_ptr<std::remove_pointer_t<lo_message>, MessageFree>;

// One TUIO message with the time tags of its enclosing bundles, outermost first.
struct TuioMessage {
  std::string path;
  MessagePtr msg;
  std::vector<TimeTag> times;
};

void WalkElement(const char* data, std::size_t size, int depth, std::vector<TimeTag>& times,
                 const std::string& file, const std::string& record,
                 std::vector<TuioMessage>& out) {
  if (size >= 8 && std::memcmp(data, "#bundle", 8) == 0) {
    if (depth >= kMaxBundleDepth)
      throw InputError::At(file, record, fmt::format("bundles nested at most {} deep", kMaxBundleDepth),
                           "deeper nesting");
    if (size < 16)
      throw InputError::At(file, record, "an OSC bundle of at least 16 bytes (header + time tag)",
                           fmt::format("{} bytes", size));
    times.push_back(TimeTag{ReadBe32(data + 8), ReadBe32(data + 12)});
    std::size_t pos = 16;
    while (pos < size) {
      if (size - pos < 4)
        throw InputError::At(file, fmt::format("{}, bundle offset {}", record, pos),
                             "a 4-byte element size", fmt::format("{} bytes left", size - pos));
      const std::uint32_t n = ReadBe32(data + pos);
      if (n == 0 || n % 4 != 0 || n > size - pos - 4)
        throw InputError::At(file, fmt::format("{}, bundle offset {}", record, pos),
                             fmt::format("an element size that is a positive multiple of 4 and "
                                         "at most the {} bytes left",
                                         size - pos - 4),
                             fmt::format("{}", n));
      WalkElement(data + pos + 4, n, depth + 1, times, file, record, out);
      pos += 4 + n;
    }
    times.pop_back();
    return;
  }
  if (size == 0 || data[0] != '/')
    throw InputError::At(file, record, "an OSC message ('/...') or bundle ('#bundle')",
                         size == 0 ? std::string("an empty element")
                                   : fmt::format("first byte 0x{:02X}",
                                                 static_cast<unsigned char>(data[0])));
  // liblo decodes (and validates) the message; it wants a mutable buffer.
  std::string copy(data, size);
  int result = 0;
  MessagePtr msg(lo_message_deserialise(copy.data(), copy.size(), &result));
  if (!msg)
    throw InputError::At(file, record, "an OSC message liblo can decode",
                         fmt::format("{} (code {})", LoErrorName(result), result));
  // liblo checked that the address is a terminated string inside the buffer.
  out.push_back(TuioMessage{std::string(data, strnlen(data, size)), std::move(msg), times});
}

// --- frame assembly ------------------------------------------------------------

struct RawContact {
  int id = 0;
  double x_in = 0.0;
  double y_in = 0.0;
  bool updated = false;  // a `set` arrived for it in this frame
};
struct RawFrame {
  double time_s = 0.0;
  std::vector<RawContact> contacts;  // sorted by id
};

struct Segment {
  int id = 0;
  int first = 0;  // frame index
  std::vector<RawContact> samples;
  bool dead = false;
  int last() const { return first + static_cast<int>(samples.size()) - 1; }
};

class Assembler {
 public:
  Assembler(const std::string& file, const DeviceGeometry& device, const TuioReadOptions& options,
            TouchRepairs& repairs, TuioStats& stats)
      : file_(file), device_(device), options_(options), repairs_(repairs), stats_(stats) {}

  void Repair(const std::string& key, const std::string& record, const std::string& what) {
    if (options_.strict)
      throw InputError::At(file_, record, "a well-formed TUIO stream (strict mode)", what);
    repairs_.Add(key, fmt::format("{}: {}: {}", file_, record, what));
  }

  void Message(const TuioMessage& m, const std::string& record, bool wrapped) {
    ++stats_.messages;
    if (m.path != "/tuio/2Dcur") {
      ++stats_.ignored_messages;
      return;
    }
    ++stats_.cur_messages;
    const std::string types = lo_message_get_types(m.msg.get());
    lo_arg** argv = lo_message_get_argv(m.msg.get());
    if (types.empty() || types[0] != 's')
      throw InputError::At(file_, record, "/tuio/2Dcur with a command string first",
                           fmt::format("type tags \",{}\"", types));
    const std::string command = ArgString(argv[0]);
    if (command == "source") {
      if (types != "ss")
        throw InputError::At(file_, record, "source with type tags \",ss\"",
                             fmt::format("\",{}\"", types));
      if (stats_.source.empty()) stats_.source = ArgString(argv[1]);
    } else if (command == "alive") {
      if (types.find_first_not_of('i', 1) != std::string::npos)
        throw InputError::At(file_, record, "alive with int32 session ids (\",si...\")",
                             fmt::format("\",{}\"", types));
      pending_alive_.clear();
      for (std::size_t i = 1; i < types.size(); ++i) pending_alive_.insert(ArgInt32(argv[i]));
      // Every frame stores its alive contacts, so an unbounded set would make
      // memory grow with frames x contacts instead of with the file.
      if (pending_alive_.size() > static_cast<std::size_t>(input::kMaxConcurrentContacts))
        throw InputError::At(file_, record,
                             fmt::format("at most {} contacts alive at once (docs/touch-formats.md)",
                                         input::kMaxConcurrentContacts),
                             fmt::format("{} session ids in one alive message", pending_alive_.size()));
      have_alive_ = true;
    } else if (command == "set") {
      if (types != "sifffff")
        throw InputError::At(file_, record, "set with type tags \",sifffff\" (s, x, y, X, Y, m)",
                             fmt::format("\",{}\"", types));
      const int id = ArgInt32(argv[1]);
      const double u = ArgFloat(argv[2]), v = ArgFloat(argv[3]);
      if (!std::isfinite(u) || !std::isfinite(v))
        throw InputError::At(file_, record, fmt::format("finite x, y for session {}", id),
                             fmt::format("({}, {})", u, v));
      pending_sets_[id] = {u, v, record};
    } else if (command == "fseq") {
      if (types != "si")
        throw InputError::At(file_, record, "fseq with type tags \",si\"",
                             fmt::format("\",{}\"", types));
      CloseFrame(ArgInt32(argv[1]), FrameTime(m, record, wrapped), record);
    } else {
      Repair("tuio.unknown_command", record, fmt::format("unknown 2Dcur command {}", input::Quote(command)));
    }
  }

  void Finish(const std::string& record) {
    if (have_alive_ || !pending_sets_.empty())
      Repair("tuio.unterminated_frame_dropped", record,
             "alive/set messages without a closing fseq at the end of the log");
  }

  std::vector<RawFrame>& frames() { return frames_; }
  double epoch_unix_s() const {
    return have_epoch_ ? static_cast<double>(epoch_ntp_s_ - kNtpUnixOffsetS)
                       : std::numeric_limits<double>::quiet_NaN();
  }

 private:
  struct PendingSet {
    double u, v;
    std::string record;
  };

  double FrameTime(const TuioMessage& m, const std::string& record, bool wrapped) {
    TimeTag tt;
    bool have = false;
    if (!m.times.empty()) {
      const bool recorder = options_.time_source == TuioTimeSource::kRecorder ||
                            (options_.time_source == TuioTimeSource::kAuto && wrapped);
      tt = recorder ? m.times.front() : m.times.back();
      have = tt.usable();
      if (options_.time_source == TuioTimeSource::kRecorder && m.times.size() < 2) have = false;
    }
    if (!have) {
      if (options_.fallback_frame_rate_hz > 0.0)
        return static_cast<double>(frames_.size()) / options_.fallback_frame_rate_hz;
      throw InputError::At(file_, record,
                           "an OSC bundle time tag to time the frame (or set a fallback frame "
                           "rate)",
                           m.times.empty() ? "a message outside any bundle"
                                           : "no usable time tag (immediate or not wrapped)");
    }
    if (!have_epoch_) {
      have_epoch_ = true;
      epoch_ntp_s_ = tt.sec;  // whole seconds keep time_s exact
    }
    return static_cast<double>(static_cast<std::int64_t>(tt.sec) - epoch_ntp_s_) +
           static_cast<double>(tt.frac) / 4294967296.0;
  }

  void CloseFrame(int fseq, double time_s, const std::string& record) {
    if (fseq == -1) {
      ++stats_.redundant_frames;
    } else if (have_fseq_ && fseq <= last_fseq_ && std::int64_t{last_fseq_} - fseq < 100) {  // no int overflow
      Repair("tuio.late_frame_dropped", record,
             fmt::format("fseq {} after fseq {} (late or repeated frame)", fseq, last_fseq_));
      have_alive_ = false;
      pending_sets_.clear();
      return;
    } else {
      if (!have_fseq_) stats_.first_fseq = fseq;
      stats_.last_fseq = fseq;
      last_fseq_ = fseq;
      have_fseq_ = true;
    }
    if (!frames_.empty() && time_s < frames_.back().time_s)
      throw InputError::At(file_, record,
                           fmt::format("frame times that do not go backwards (previous frame at "
                                       "{:.6f} s)",
                                       frames_.back().time_s),
                           fmt::format("{:.6f} s", time_s));
    if (have_alive_) alive_ = pending_alive_;
    std::set<int> updated;
    for (const auto& [id, s] : pending_sets_) {
      if (alive_.count(id) == 0) {
        Repair("tuio.set_not_alive", s.record,
               fmt::format("set for session {} which is not alive; ignored", id));
        continue;
      }
      PointIn p = NormalizedToInches(device_, s.u, s.v);
      const double tol = options_.outside_tolerance_in;
      const double dx = std::max({0.0, -p.x_in, p.x_in - device_.width_in});
      const double dy = std::max({0.0, -p.y_in, p.y_in - device_.height_in});
      if (dx > 0.0 || dy > 0.0) {
        const std::string what = fmt::format(
            "session {} at normalised ({}, {}) = ({:.4f}, {:.4f}) in, outside the {:.3f} x "
            "{:.3f} in screen",
            id, s.u, s.v, p.x_in, p.y_in, device_.width_in, device_.height_in);
        if (dx > tol || dy > tol)
          throw InputError::At(file_, s.record,
                               fmt::format("a position on the screen (tolerance {} in)", tol),
                               what);
        Repair("tuio.position_clamped", s.record, what + "; clamped");
        p.x_in = std::clamp(p.x_in, 0.0, device_.width_in);
        p.y_in = std::clamp(p.y_in, 0.0, device_.height_in);
      }
      position_[id] = p;
      updated.insert(id);
    }
    for (auto it = position_.begin(); it != position_.end();)
      it = alive_.count(it->first) ? std::next(it) : position_.erase(it);

    RawFrame frame{time_s, {}};
    for (int id : alive_) {
      auto p = position_.find(id);
      if (p == position_.end()) {
        if (no_position_reported_.insert(id).second)
          Repair("tuio.alive_without_position", record,
                 fmt::format("session {} alive before any set; left out until its first set", id));
        continue;
      }
      frame.contacts.push_back(RawContact{id, p->second.x_in, p->second.y_in, updated.count(id) > 0});
    }
    for (int id : alive_) session_ids_.insert(id);
    stats_.max_concurrent = std::max(stats_.max_concurrent, static_cast<int>(alive_.size()));
    if (alive_.empty()) ++stats_.empty_alive_frames;
    ++stats_.frames;
    stats_.session_ids.assign(session_ids_.begin(), session_ids_.end());
    frames_.push_back(std::move(frame));
    have_alive_ = false;
    pending_sets_.clear();
  }

  const std::string& file_;
  const DeviceGeometry& device_;
  const TuioReadOptions& options_;
  TouchRepairs& repairs_;
  TuioStats& stats_;

  std::set<int> pending_alive_;
  bool have_alive_ = false;
  std::map<int, PendingSet> pending_sets_;
  std::set<int> alive_;
  std::map<int, PointIn> position_;
  std::set<int> no_position_reported_;
  std::set<int> session_ids_;
  std::vector<RawFrame> frames_;
  int last_fseq_ = 0;
  bool have_fseq_ = false;
  bool have_epoch_ = false;
  std::int64_t epoch_ntp_s_ = 0;
};

std::vector<Segment> BuildSegments(const std::vector<RawFrame>& frames) {
  std::vector<Segment> segments;
  std::map<int, std::size_t> open;  // id -> segment index continuing into the next frame
  for (int k = 0; k < static_cast<int>(frames.size()); ++k) {
    std::map<int, std::size_t> next;
    for (const RawContact& c : frames[k].contacts) {
      auto it = open.find(c.id);
      std::size_t s;
      if (it != open.end() && segments[it->second].last() == k - 1) {
        s = it->second;
      } else {
        segments.push_back(Segment{c.id, k, {}, false});
        s = segments.size() - 1;
      }
      segments[s].samples.push_back(c);
      next[c.id] = s;
    }
    open = std::move(next);
  }
  return segments;
}

bool Overlaps(const Segment& a, int first, int last) { return a.first <= last && first <= a.last(); }

void Rejoin(std::vector<Segment>& segs, const std::vector<RawFrame>& frames,
            const TuioReadOptions& options, const std::function<void(const std::string&, const std::string&)>& repair) {
  if (options.rejoin_gap_s <= 0.0) return;
  std::vector<std::size_t> order(segs.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::stable_sort(order.begin(), order.end(),
                   [&](std::size_t a, std::size_t b) { return segs[a].first < segs[b].first; });
  for (std::size_t bi : order) {
    Segment& b = segs[bi];
    if (b.dead) continue;
    std::size_t best = segs.size();
    double best_d = options.rejoin_distance_in;
    for (std::size_t ai = 0; ai < segs.size(); ++ai) {
      const Segment& a = segs[ai];
      if (ai == bi || a.dead || a.last() >= b.first) continue;
      const double gap_s = frames[b.first].time_s - frames[a.last() + 1].time_s;
      if (gap_s > options.rejoin_gap_s) continue;
      const RawContact& pa = a.samples.back();
      const RawContact& pb = b.samples.front();
      const double d = std::hypot(pa.x_in - pb.x_in, pa.y_in - pb.y_in);
      if (d > best_d) continue;
      // The merged contact keeps a's id; no other contact may hold it meanwhile.
      bool clash = false;
      for (std::size_t ci = 0; ci < segs.size() && !clash; ++ci)
        clash = ci != ai && ci != bi && !segs[ci].dead && segs[ci].id == a.id &&
                Overlaps(segs[ci], a.last() + 1, b.last());
      if (clash) continue;
      best = ai;
      best_d = d;
    }
    if (best == segs.size()) continue;
    Segment& a = segs[best];
    repair("tuio.contact_rejoined",
           fmt::format("frames {}..{}: session {} lifted at {:.4f} s and session {} touched at "
                       "{:.4f} s, {:.3f} in away; merged into session {}",
                       a.last() + 1, b.first, a.id, frames[a.last() + 1].time_s, b.id,
                       frames[b.first].time_s, best_d, a.id));
    RawContact hold = a.samples.back();
    hold.updated = false;
    for (int k = a.last() + 1; k < b.first; ++k) a.samples.push_back(hold);
    for (RawContact c : b.samples) {
      c.id = a.id;
      a.samples.push_back(c);
    }
    b.dead = true;
  }
}

void CutStuck(std::vector<Segment>& segs, const std::vector<RawFrame>& frames,
              const TuioReadOptions& options,
              const std::function<void(const std::string&, const std::string&)>& repair) {
  if (options.stuck_timeout_s <= 0.0) return;
  const int n = static_cast<int>(frames.size());
  // updates_before[k] = number of `set` updates in frames [0, k).
  std::vector<int> updates_before(n + 1, 0);
  for (const Segment& s : segs) {
    if (s.dead) continue;
    for (std::size_t j = 0; j < s.samples.size(); ++j)
      if (s.samples[j].updated) ++updates_before[s.first + static_cast<int>(j) + 1];
  }
  for (int k = 0; k < n; ++k) updates_before[k + 1] += updates_before[k];

  // Cutting only drops silent samples, so the update counts stay valid while
  // resumed parts are appended and scanned in turn.
  for (std::size_t i = 0; i < segs.size(); ++i) {
    if (segs[i].dead) continue;
    Segment& s = segs[i];
    int last_update = s.first;  // a segment starts with a `set`, or with a rejoined one
    for (int k = s.first + 1; k <= s.last(); ++k) {
      if (s.samples[k - s.first].updated) {
        last_update = k;
        continue;
      }
      const double silent_s = frames[k].time_s - frames[last_update].time_s;
      const bool others_moved = updates_before[k + 1] - updates_before[last_update + 1] > 0;
      if (silent_s <= options.stuck_timeout_s || !others_moved) continue;
      int resume = k + 1;
      while (resume <= s.last() && !s.samples[resume - s.first].updated) ++resume;
      repair("tuio.stuck_contact_cut",
             fmt::format("session {}: no set for {:.3f} s after {:.4f} s while others moved; "
                         "ended at {:.4f} s{}",
                         s.id, silent_s, frames[last_update].time_s, frames[last_update + 1].time_s,
                         resume <= s.last()
                             ? fmt::format(", touching again at {:.4f} s", frames[resume].time_s)
                             : std::string()));
      Segment rest{s.id, resume, {}, false};
      if (resume <= s.last())
        rest.samples.assign(s.samples.begin() + (resume - s.first), s.samples.end());
      s.samples.resize(static_cast<std::size_t>(last_update - s.first + 1));
      if (!rest.samples.empty()) segs.push_back(std::move(rest));  // invalidates `s`
      break;
    }
  }
}

int PhaseOrder(TouchPhase p) { return p == TouchPhase::kEnd ? 0 : p == TouchPhase::kBegin ? 1 : 2; }

// --- writer helpers --------------------------------------------------------------

lo_timetag ToTimeTag(const std::filesystem::path& path, double epoch_unix_s, double time_s) {
  const double base = std::floor(epoch_unix_s);
  const double rem = (epoch_unix_s - base) + time_s;
  const double whole = std::floor(rem);
  double frac = std::round((rem - whole) * 4294967296.0);
  double sec = base + whole + static_cast<double>(kNtpUnixOffsetS);
  if (frac >= 4294967296.0) {
    frac -= 4294967296.0;
    sec += 1.0;
  }
  if (sec < 0.0 || sec >= 4294967296.0)
    throw InputError::At(path.string(), fmt::format("frame at {} s", time_s),
                         "a time representable as an NTP time tag (1900..2036)",
                         fmt::format("unix time {}", epoch_unix_s + time_s));
  lo_timetag tt;
  tt.sec = static_cast<std::uint32_t>(sec);
  tt.frac = static_cast<std::uint32_t>(frac);
  return tt;
}

struct BundleFree {
  void operator()(lo_bundle b) const { lo_bundle_free_recursive(b); }
};
using BundlePtr = std::unique_ptr<std::remove_pointer_t<lo_bundle>, BundleFree>;

void Check(bool ok, const std::filesystem::path& path, const char* what) {
  if (!ok) throw IoError(fmt::format("{}: liblo failed to {}", path.string(), what));
}

lo_message NewCommand(const std::filesystem::path& path, const char* command) {
  lo_message m = lo_message_new();
  Check(m != nullptr, path, "allocate a message");
  Check(lo_message_add_string(m, command) == 0, path, "add a string");
  return m;
}

}  // namespace

TouchLog ReadTuioLog(const std::filesystem::path& path, const DeviceGeometry& device,
                     const TuioReadOptions& options, TuioStats* stats_out) {
  const std::string file = path.string();
  TouchLog log;
  log.device = device;
  log.source_file = path;
  TuioStats stats;
  const std::string data = ReadFile(path);
  const std::vector<Packet> packets = SlipDecode(data, file, options, log.repairs);
  stats.packets = static_cast<int>(packets.size());

  Assembler assembler(file, device, options, log.repairs, stats);
  std::string last_record = "end of file";
  for (std::size_t i = 0; i < packets.size(); ++i) {
    const Packet& p = packets[i];
    const std::string record = PacketRecord(i, p.offset);
    std::vector<TuioMessage> messages;
    std::vector<TimeTag> times;
    WalkElement(p.bytes.data(), p.bytes.size(), 0, times, file, record, messages);
    // A recorder wraps the bridge's bundle in its own: the messages sit two deep.
    const bool wrapped = std::any_of(messages.begin(), messages.end(),
                                     [](const TuioMessage& m) { return m.times.size() >= 2; });
    stats.recorder_wrapped = stats.recorder_wrapped || wrapped;
    for (const TuioMessage& m : messages) assembler.Message(m, record, wrapped);
    last_record = record;
  }
  assembler.Finish(last_record);
  if (stats.frames == 0)
    throw InputError::At(file, "", "at least one /tuio/2Dcur frame (alive ... fseq)",
                         fmt::format("{} packets, {} OSC messages, {} of them /tuio/2Dcur",
                                     stats.packets, stats.messages, stats.cur_messages));
  std::vector<RawFrame>& frames = assembler.frames();
  log.epoch_unix_s = assembler.epoch_unix_s();

  auto repair = [&](const std::string& key, const std::string& what) {
    if (options.strict) throw InputError::At(file, "", "a well-formed TUIO stream (strict mode)", what);
    log.repairs.Add(key, fmt::format("{}: {}", file, what));
  };
  std::vector<Segment> segs = BuildSegments(frames);
  Rejoin(segs, frames, options, repair);
  CutStuck(segs, frames, options, repair);

  const int n = static_cast<int>(frames.size());
  log.frames.resize(frames.size());
  for (int k = 0; k < n; ++k) log.frames[k].time_s = frames[k].time_s;
  for (const Segment& s : segs) {
    if (s.dead || s.samples.empty()) continue;
    const RawContact& first = s.samples.front();
    log.events.push_back(TouchEvent{frames[s.first].time_s, s.id, first.x_in, first.y_in,
                                    TouchPhase::kBegin});
    log.frames[s.first].contacts.push_back(TouchContact{s.id, first.x_in, first.y_in});
    const RawContact* emitted = &first;
    for (int k = s.first + 1; k <= s.last(); ++k) {
      const RawContact& c = s.samples[k - s.first];
      log.frames[k].contacts.push_back(TouchContact{s.id, c.x_in, c.y_in});
      if (c.x_in != emitted->x_in || c.y_in != emitted->y_in) {
        log.events.push_back(TouchEvent{frames[k].time_s, s.id, c.x_in, c.y_in, TouchPhase::kMove});
        emitted = &c;
      }
    }
    double end_s;
    if (s.last() + 1 < n) {
      end_s = frames[s.last() + 1].time_s;
    } else {
      end_s = frames.back().time_s;
      repair("tuio.missing_end_closed",
             fmt::format("session {} still alive in the last frame; ended at {:.4f} s", s.id, end_s));
    }
    log.events.push_back(TouchEvent{end_s, s.id, emitted->x_in, emitted->y_in, TouchPhase::kEnd});
  }
  for (TouchFrame& f : log.frames)
    std::sort(f.contacts.begin(), f.contacts.end(),
              [](const TouchContact& a, const TouchContact& b) { return a.contact_id < b.contact_id; });
  std::stable_sort(log.events.begin(), log.events.end(), [](const TouchEvent& a, const TouchEvent& b) {
    if (a.time_s != b.time_s) return a.time_s < b.time_s;
    if (a.phase != b.phase) return PhaseOrder(a.phase) < PhaseOrder(b.phase);
    return a.contact_id < b.contact_id;
  });
  if (stats_out != nullptr) *stats_out = std::move(stats);
  return log;
}

void WriteTuioLog(const std::filesystem::path& path, const TouchLog& log,
                  const TuioWriteOptions& options) {
  const std::vector<TouchFrame> frames =
      log.frames.empty() ? FramesFromEvents(log.events) : log.frames;
  double epoch = options.epoch_unix_s;
  if (!std::isfinite(epoch)) epoch = std::isfinite(log.epoch_unix_s) ? log.epoch_unix_s : 0.0;

  std::string out;
  std::map<int, std::pair<float, float>> previous;  // id -> last position sent
  double previous_time = -std::numeric_limits<double>::infinity();
  int fseq = options.first_fseq;
  for (const TouchFrame& frame : frames) {
    if (!std::isfinite(frame.time_s) || frame.time_s < previous_time)
      throw InputError::At(path.string(), fmt::format("frame at {} s", frame.time_s),
                           "finite frame times in increasing order",
                           fmt::format("after {} s", previous_time));
    const lo_timetag rec_tt = ToTimeTag(path, epoch, frame.time_s);
    const lo_timetag src_tt = ToTimeTag(path, epoch, frame.time_s + options.source_clock_offset_s);
    BundlePtr tuio(lo_bundle_new(src_tt));
    Check(tuio != nullptr, path, "allocate a bundle");
    auto add = [&](lo_message m) {
      Check(lo_bundle_add_message(tuio.get(), "/tuio/2Dcur", m) == 0, path, "add a message");
    };
    if (!options.source.empty()) {
      lo_message m = NewCommand(path, "source");
      Check(lo_message_add_string(m, options.source.c_str()) == 0, path, "add a string");
      add(m);
    }
    lo_message alive = NewCommand(path, "alive");
    for (const TouchContact& c : frame.contacts)
      Check(lo_message_add_int32(alive, c.contact_id) == 0, path, "add an int32");
    add(alive);
    const double dt = frame.time_s - previous_time;
    std::map<int, std::pair<float, float>> now;
    for (const TouchContact& c : frame.contacts) {
      if (!std::isfinite(c.x_in) || !std::isfinite(c.y_in))
        throw InputError::At(path.string(),
                             fmt::format("frame at {} s, contact {}", frame.time_s, c.contact_id),
                             "a finite position", "NaN or infinity");
      const auto [u, v] = InchesToNormalized(log.device, PointIn{c.x_in, c.y_in});
      const std::pair<float, float> uv{static_cast<float>(u), static_cast<float>(v)};
      now[c.contact_id] = uv;
      auto prev = previous.find(c.contact_id);
      const bool moved = prev == previous.end() || prev->second != uv;
      if (!moved && !options.full_update) continue;
      // Velocity in normalised units per second, as TUIO's X, Y; m is left 0.
      float vx = 0.0f, vy = 0.0f;
      if (prev != previous.end() && dt > 0.0 && std::isfinite(dt)) {
        vx = static_cast<float>((uv.first - prev->second.first) / dt);
        vy = static_cast<float>((uv.second - prev->second.second) / dt);
      }
      lo_message set = NewCommand(path, "set");
      Check(lo_message_add_int32(set, c.contact_id) == 0 && lo_message_add_float(set, uv.first) == 0 &&
                lo_message_add_float(set, uv.second) == 0 && lo_message_add_float(set, vx) == 0 &&
                lo_message_add_float(set, vy) == 0 && lo_message_add_float(set, 0.0f) == 0,
            path, "add set arguments");
      add(set);
    }
    lo_message seq = NewCommand(path, "fseq");
    Check(lo_message_add_int32(seq, fseq) == 0, path, "add an int32");
    // TUIO's frame counter is a wrapping int32 (no signed overflow).
    fseq = static_cast<std::int32_t>(static_cast<std::uint32_t>(fseq) + 1u);
    add(seq);

    lo_bundle to_write = tuio.get();
    BundlePtr recorder;
    if (options.wrap_in_recorder_bundle) {
      recorder.reset(lo_bundle_new(rec_tt));
      Check(recorder != nullptr, path, "allocate a bundle");
      Check(lo_bundle_add_bundle(recorder.get(), tuio.get()) == 0, path, "nest a bundle");
      (void)tuio.release();  // the recorder bundle holds the reference now and frees it
      to_write = recorder.get();
    }
    std::size_t size = 0;
    void* bytes = lo_bundle_serialise(to_write, nullptr, &size);
    Check(bytes != nullptr, path, "serialise a bundle");
    SlipAppend(out, bytes, size);
    std::free(bytes);
    previous = std::move(now);
    previous_time = frame.time_s;
  }
  WriteFileAtomic(path, out);
}

}  // namespace handpose::io
