// TUIO 1.1 /tuio/2Dcur logs: the real boing/mtdev recording, writer round
// trips, debouncing and malformed input. An independent SLIP/OSC decoder in
// Debian's Python (kPyDecoder) checks the reader and the writer's bytes.
#include "handpose/touch/tuio.hpp"

#include <fmt/format.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <sstream>
#include <string>

#include "handpose/core/atomic_file.hpp"
#include "handpose/core/error.hpp"
#include "testing/testing.hpp"

namespace handpose::io {
namespace {
namespace HANDPOSE_TEST_FILE_ID {

using ::handpose::testing::DebianPython;
using ::handpose::testing::FixturesDir;
using ::handpose::testing::RunProcess;
using ::handpose::testing::TempDir;

// Prints "packets N" then, per 2Dcur fseq, "frame FSEQ TIME id:u:v ..." with
// TIME = outermost time tag minus the whole second of the first one.
constexpr const char* kPyDecoder = R"PY(
import struct, sys
d = open(sys.argv[1], 'rb').read()
packets, cur, esc = [], bytearray(), False
for b in d:
    if esc:
        cur.append({0xDC: 0xC0, 0xDD: 0xDB}[b]); esc = False
    elif b == 0xC0:
        if cur: packets.append(bytes(cur)); cur = bytearray()
    elif b == 0xDB: esc = True
    else: cur.append(b)
def ostr(b, i):
    j = b.index(b'\0', i); return b[i:j].decode(), (j + 4) & ~3
def walk(b, tags, out):
    if b.startswith(b'#bundle\0'):
        sec, frac = struct.unpack('>II', b[8:16]); i = 16
        while i < len(b):
            n, = struct.unpack('>i', b[i:i+4]); walk(b[i+4:i+4+n], tags + [(sec, frac)], out); i += 4 + n
        return
    addr, i = ostr(b, 0); types, i = ostr(b, i); args = []
    for c in types[1:]:
        if c == 'i': args.append(struct.unpack('>i', b[i:i+4])[0]); i += 4
        elif c == 'f': args.append(struct.unpack('>f', b[i:i+4])[0]); i += 4
        elif c == 's': v, i = ostr(b, i); args.append(v)
    out.append((addr, args, tags))
print('packets', len(packets))
alive, pos, sec0 = [], {}, None
for p in packets:
    msgs = []; walk(p, [], msgs)
    for addr, args, tags in msgs:
        if addr != '/tuio/2Dcur': continue
        if args[0] == 'alive': alive = args[1:]
        elif args[0] == 'set': pos[args[1]] = (args[2], args[3])
        elif args[0] == 'fseq':
            sec, frac = tags[0]
            if sec0 is None: sec0 = sec
            pos = {k: v for k, v in pos.items() if k in alive}
            print('frame', args[1], repr((sec - sec0) + frac / 2**32),
                  ' '.join('%d:%r:%r' % (k, pos[k][0], pos[k][1]) for k in sorted(alive)))
)PY";

struct PyFrame {
  int fseq = 0;
  double time_s = 0.0;
  std::map<int, std::pair<double, double>> uv;
};
struct PyDecode {
  int packets = -1;
  std::vector<PyFrame> frames;
};

PyDecode DecodeWithPython(const std::filesystem::path& file) {
  PyDecode out;
  TempDir dir;
  ::handpose::testing::WriteText(dir / "decode.py", kPyDecoder);
  const auto r = RunProcess({DebianPython(), (dir / "decode.py").string(), file.string()});
  EXPECT_EQ(r.exit_code, 0) << r.err;
  std::istringstream in(r.out);
  std::string line;
  while (std::getline(in, line)) {
    std::istringstream ls(line);
    std::string tag;
    ls >> tag;
    if (tag == "packets") {
      ls >> out.packets;
    } else if (tag == "frame") {
      PyFrame f;
      ls >> f.fseq >> f.time_s;
      std::string c;
      while (ls >> c) {
        const auto a = c.find(':'), b = c.rfind(':');
        f.uv[std::stoi(c.substr(0, a))] = {std::stod(c.substr(a + 1, b - a - 1)),
                                           std::stod(c.substr(b + 1))};
      }
      out.frames.push_back(std::move(f));
    }
  }
  return out;
}

// Compares the reader's frames with the Python decode, in normalised units.
void ExpectFramesMatchPython(const TouchLog& log, const PyDecode& py, double tol_s) {
  ASSERT_EQ(log.frames.size(), py.frames.size());
  for (std::size_t k = 0; k < py.frames.size(); ++k) {
    const TouchFrame& f = log.frames[k];
    EXPECT_NEAR(f.time_s, py.frames[k].time_s, tol_s) << "frame " << k;
    ASSERT_EQ(f.contacts.size(), py.frames[k].uv.size()) << "frame " << k;
    for (const TouchContact& c : f.contacts) {
      auto it = py.frames[k].uv.find(c.contact_id);
      ASSERT_NE(it, py.frames[k].uv.end()) << "frame " << k << " id " << c.contact_id;
      const auto [u, v] = InchesToNormalized(log.device, PointIn{c.x_in, c.y_in});
      EXPECT_NEAR(u, it->second.first, 1e-12) << "frame " << k;
      EXPECT_NEAR(v, it->second.second, 1e-12) << "frame " << k;
    }
  }
}

std::size_t CountBytes(const std::string& data, std::string_view needle) {
  std::size_t n = 0;
  for (std::size_t pos = data.find(needle); pos != std::string::npos; pos = data.find(needle, pos + 1))
    ++n;
  return n;
}

TEST(TuioFixture, BoingMtdevLogMatchesSourcesAndAnIndependentDecoder) {
  HANDPOSE_REQUIRE_FIXTURES();
  const auto path = FixturesDir() / "tuio" / "osclog.osc";
  const DeviceGeometry dev = DeviceGeometry::IPad2();
  TuioStats stats;
  const TouchLog log = ReadTuioLog(path, dev, {}, &stats);

  // Values listed in fixtures/SOURCES.md.
  EXPECT_EQ(stats.packets, 278);
  EXPECT_EQ(stats.frames, 139);
  EXPECT_EQ(stats.first_fseq, 853);
  EXPECT_EQ(stats.last_fseq, 991);
  EXPECT_EQ(stats.max_concurrent, 3);
  EXPECT_EQ(stats.session_ids, (std::vector<int>{39, 40, 41, 42, 43}));
  EXPECT_EQ(stats.empty_alive_frames, 2);
  EXPECT_EQ(stats.redundant_frames, 0);
  EXPECT_TRUE(stats.recorder_wrapped);
  EXPECT_EQ(stats.source, "mtdev:///dev/input/event6");
  EXPECT_NEAR(log.frames.back().time_s - log.frames.front().time_s, 2.3, 0.05);
  EXPECT_EQ(log.repairs.Total(), 0) << log.repairs.Summary();
  // Recorded 2011-10-03 (NTP seconds 0xD234519B).
  EXPECT_DOUBLE_EQ(log.epoch_unix_s, 0xD234519B - 2208988800.0);
  // Five session ids, each one contact from touch to lift.
  EXPECT_EQ(std::count_if(log.events.begin(), log.events.end(),
                          [](const TouchEvent& e) { return e.phase == TouchPhase::kBegin; }),
            5);
  // First set of the log: session 39 at (0.118021, 0.455972), float32 values.
  ASSERT_EQ(log.frames.front().contacts.size(), 1u);
  EXPECT_EQ(log.frames.front().contacts[0].contact_id, 39);
  EXPECT_NEAR(log.frames.front().contacts[0].x_in, 0.11802083253860474 * dev.width_in, 1e-12);
  EXPECT_NEAR(log.frames.front().contacts[0].y_in, 0.45597222447395325 * dev.height_in, 1e-12);

  // Plain byte scans: every packet is framed by two END bytes, and the
  // address string occurs once per 2Dcur message (no escapes inside it).
  const std::string raw = ReadFile(path);
  EXPECT_EQ(CountBytes(raw, "\xC0") % 2, 0u);
  EXPECT_EQ(static_cast<std::size_t>(stats.packets), CountBytes(raw, "\xC0") / 2);
  EXPECT_EQ(static_cast<std::size_t>(stats.cur_messages), CountBytes(raw, "/tuio/2Dcur"));
  EXPECT_EQ(static_cast<std::size_t>(stats.ignored_messages), CountBytes(raw, "/tuio/2Dblb"));

  HANDPOSE_REQUIRE_PYTHON_MODULE("struct");  // the independent decode
  const PyDecode py = DecodeWithPython(path);
  EXPECT_EQ(py.packets, stats.packets);
  ASSERT_EQ(py.frames.size(), 139u);
  EXPECT_EQ(py.frames.front().fseq, 853);
  EXPECT_EQ(py.frames.back().fseq, 991);
  ExpectFramesMatchPython(log, py, 1e-9);
}

TEST(TuioFixture, BridgeClockIsAnOption) {
  HANDPOSE_REQUIRE_FIXTURES();
  TuioReadOptions opt;
  opt.time_source = TuioTimeSource::kSource;
  const TouchLog src = ReadTuioLog(FixturesDir() / "tuio" / "osclog.osc", DeviceGeometry::IPad2(), opt);
  const TouchLog rec = ReadTuioLog(FixturesDir() / "tuio" / "osclog.osc", DeviceGeometry::IPad2());
  ASSERT_EQ(src.frames.size(), rec.frames.size());
  // The bridge's clock runs about 2.28 s ahead of the recorder's (NTP 0xD234519D.A00F vs 0xD234519B.5914).
  const double offset = (src.epoch_unix_s + src.frames[0].time_s) - (rec.epoch_unix_s + rec.frames[0].time_s);
  EXPECT_NEAR(offset, (0xD234519D + 0xA00F7800 / 4294967296.0) - (0xD234519B + 0x59148000 / 4294967296.0), 1e-6);
}

TouchLog SyntheticLog(const DeviceGeometry& dev) {
  TouchLog log;
  log.device = dev;
  log.events = {
      {0.000, 1, 1.25, 2.5, TouchPhase::kBegin},   {0.010, 1, 1.30, 2.45, TouchPhase::kMove},
      {0.010, 2, 3.1, 1.7, TouchPhase::kBegin},    {0.020, 3, 6.0, 4.9, TouchPhase::kBegin},
      {0.020, 2, 3.2, 1.8, TouchPhase::kMove},     {0.0333333333, 1, 1.35, 2.4, TouchPhase::kMove},
      // TUIO has no lift position: an end is where its contact was last seen.
      {0.05, 2, 3.2, 1.8, TouchPhase::kEnd},       {0.06, 1, 1.35, 2.4, TouchPhase::kEnd},
      {0.07, 2, 0.001, 5.8, TouchPhase::kBegin},   {0.08, 3, 6.0, 4.9, TouchPhase::kEnd},
      {0.085, 2, 0.002, 5.7, TouchPhase::kMove},   {0.09, 2, 0.002, 5.7, TouchPhase::kEnd},
  };
  return log;
}

std::vector<TouchEvent> Canonical(std::vector<TouchEvent> e) {
  auto order = [](TouchPhase p) { return p == TouchPhase::kEnd ? 0 : p == TouchPhase::kBegin ? 1 : 2; };
  std::stable_sort(e.begin(), e.end(), [&](const TouchEvent& a, const TouchEvent& b) {
    if (a.time_s != b.time_s) return a.time_s < b.time_s;
    if (a.phase != b.phase) return order(a.phase) < order(b.phase);
    return a.contact_id < b.contact_id;
  });
  return e;
}

TEST(TuioWriter, RoundTripsThroughLibloBytes) {
  TempDir dir;
  for (ScreenOrientation o : {ScreenOrientation::kLandscape, ScreenOrientation::kLandscapeLeft}) {
    for (bool wrap : {true, false}) {
      for (bool full : {false, true}) {
        SCOPED_TRACE(fmt::format("{} wrap={} full={}", ToString(o), wrap, full));
        DeviceGeometry dev;
        dev.orientation = o;
        const TouchLog log = SyntheticLog(dev);
        TuioWriteOptions wo;
        wo.wrap_in_recorder_bundle = wrap;
        wo.full_update = full;
        wo.first_fseq = 100;
        wo.epoch_unix_s = 1.7e9;
        const auto path = dir / "synth.osc";
        WriteTuioLog(path, log, wo);
        TuioStats stats;
        const TouchLog back = ReadTuioLog(path, dev, {}, &stats);
        EXPECT_EQ(back.repairs.Total(), 0) << back.repairs.Summary();
        EXPECT_EQ(stats.recorder_wrapped, wrap);
        EXPECT_EQ(stats.first_fseq, 100);
        EXPECT_EQ(stats.source, "handpose-synth");
        EXPECT_DOUBLE_EQ(back.epoch_unix_s, 1.7e9);
        const auto want = Canonical(log.events);
        ASSERT_EQ(back.events.size(), want.size());
        for (std::size_t i = 0; i < want.size(); ++i) {
          EXPECT_NEAR(back.events[i].time_s, want[i].time_s, 1e-9) << i;  // NTP: 2^-32 s
          EXPECT_EQ(back.events[i].contact_id, want[i].contact_id) << i;
          EXPECT_EQ(back.events[i].phase, want[i].phase) << i;
          // float32 normalised coordinates: ~6e-8 of the screen size.
          EXPECT_NEAR(back.events[i].x_in, want[i].x_in, 1e-6) << i;
          EXPECT_NEAR(back.events[i].y_in, want[i].y_in, 1e-6) << i;
        }
        if (!DebianPython().empty() && wrap && !full) {
          const PyDecode py = DecodeWithPython(path);
          EXPECT_EQ(py.packets, static_cast<int>(FramesFromEvents(log.events).size()));
          ExpectFramesMatchPython(back, py, 1e-9);
        }
      }
    }
  }
}

TEST(TuioWriter, BridgeClockOffsetShowsOnlyInTheSourceTimeTags) {
  TempDir dir;
  const TouchLog log = SyntheticLog(DeviceGeometry::IPad2());
  TuioWriteOptions wo;
  wo.epoch_unix_s = 1.3e9;
  wo.source_clock_offset_s = 2.5;
  WriteTuioLog(dir / "offset.osc", log, wo);
  TuioReadOptions src;
  src.time_source = TuioTimeSource::kSource;
  const TouchLog a = ReadTuioLog(dir / "offset.osc", log.device);
  const TouchLog b = ReadTuioLog(dir / "offset.osc", log.device, src);
  ASSERT_EQ(a.frames.size(), b.frames.size());
  for (std::size_t k = 0; k < a.frames.size(); ++k) {
    EXPECT_NEAR(a.epoch_unix_s + a.frames[k].time_s, 1.3e9 + FramesFromEvents(log.events)[k].time_s, 1e-6);
    EXPECT_NEAR((b.epoch_unix_s + b.frames[k].time_s) - (a.epoch_unix_s + a.frames[k].time_s), 2.5, 1e-6);
  }
}

// 100 Hz frames: contact 10 drops out for two frames and comes back as 11 a hair
// away; contact 20 never gets another set after touching while 10 moves; 30
// lifts and 31 touches far away; 32 touches where 30 was, but 0.3 s later.
TouchLog DebounceScenario() {
  TouchLog log;
  for (int k = 0; k <= 600; ++k) {
    TouchFrame f{k * 0.01, {}};
    const double x10 = 1.0 + 0.004 * k;
    if (k < 300) f.contacts.push_back({10, x10, 2.0});
    if (k >= 302 && k < 600) f.contacts.push_back({11, x10, 2.0});
    if (k >= 50 && k < 600) f.contacts.push_back({20, 5.0, 3.0});
    if (k >= 100 && k < 150) f.contacts.push_back({30, 2.0 + 0.001 * k, 4.0});
    if (k >= 151 && k < 200) f.contacts.push_back({31, 6.0, 1.0 + 0.001 * k});
    if (k >= 180 && k < 220) f.contacts.push_back({32, 2.15, 4.0 + 0.001 * k});
    std::sort(f.contacts.begin(), f.contacts.end(),
              [](const TouchContact& a, const TouchContact& b) { return a.contact_id < b.contact_id; });
    log.frames.push_back(std::move(f));
  }
  return log;
}

std::vector<int> Ids(const TouchFrame& f) {
  std::vector<int> ids;
  for (const auto& c : f.contacts) ids.push_back(c.contact_id);
  return ids;
}

TEST(TuioDebounce, MergesDropoutsAndCutsStuckContacts) {
  TempDir dir;
  const TouchLog scenario = DebounceScenario();
  WriteTuioLog(dir / "d.osc", scenario);
  const TouchLog log = ReadTuioLog(dir / "d.osc", scenario.device);

  EXPECT_EQ(log.repairs.Count("tuio.contact_rejoined"), 1) << log.repairs.Summary();
  EXPECT_EQ(log.repairs.Count("tuio.stuck_contact_cut"), 1) << log.repairs.Summary();
  EXPECT_EQ(log.repairs.Total(), 2) << log.repairs.Summary();
  ASSERT_EQ(log.frames.size(), 601u);
  // The dropout frames hold 10 at its last position; 11 is gone.
  EXPECT_EQ(Ids(log.frames[300]), (std::vector<int>{10}));
  EXPECT_NEAR(log.frames[301].contacts[0].x_in, 1.0 + 0.004 * 299, 1e-6);
  EXPECT_EQ(Ids(log.frames[400]), (std::vector<int>{10}));
  // 20 touched at frame 50 and never moved: it ends right after, at frame 51.
  EXPECT_EQ(Ids(log.frames[50]), (std::vector<int>{10, 20}));
  EXPECT_EQ(Ids(log.frames[51]), (std::vector<int>{10}));
  // Genuine lifts are kept apart.
  EXPECT_EQ(Ids(log.frames[190]), (std::vector<int>{10, 31, 32}));

  std::map<int, int> begins;
  for (const TouchEvent& e : log.events)
    if (e.phase == TouchPhase::kBegin) ++begins[e.contact_id];
  EXPECT_EQ(begins, (std::map<int, int>{{10, 1}, {20, 1}, {30, 1}, {31, 1}, {32, 1}}));
  const auto end20 = std::find_if(log.events.begin(), log.events.end(), [](const TouchEvent& e) {
    return e.contact_id == 20 && e.phase == TouchPhase::kEnd;
  });
  ASSERT_NE(end20, log.events.end());
  EXPECT_NEAR(end20->time_s, 0.51, 1e-9);
  // The frame view and the events agree wherever events happen.
  const std::vector<TouchFrame> from_events = FramesFromEvents(log.events);
  for (const TouchFrame& fe : from_events) {
    const auto k = static_cast<std::size_t>(std::lround(fe.time_s / 0.01));
    EXPECT_EQ(Ids(fe), Ids(log.frames[k])) << "t=" << fe.time_s;
  }

  TuioReadOptions off;
  off.rejoin_gap_s = 0.0;
  off.stuck_timeout_s = 0.0;
  const TouchLog raw = ReadTuioLog(dir / "d.osc", scenario.device, off);
  EXPECT_EQ(raw.repairs.Total(), 0) << raw.repairs.Summary();
  EXPECT_EQ(Ids(raw.frames[300]), (std::vector<int>{20}));
  EXPECT_EQ(Ids(raw.frames[400]), (std::vector<int>{11, 20}));

  TuioReadOptions strict;
  strict.strict = true;
  EXPECT_THROW(ReadTuioLog(dir / "d.osc", scenario.device, strict), InputError);
}

TEST(TuioDebounce, AStillHandIsNotStuck) {
  TempDir dir;
  TouchLog log;
  for (int k = 0; k <= 500; ++k) {
    TouchFrame f{k * 0.01, {}};
    if (k < 500) f.contacts = {{1, 2.0, 2.0}, {2, 3.0, 2.5}};
    log.frames.push_back(f);
  }
  WriteTuioLog(dir / "still.osc", log);
  const TouchLog back = ReadTuioLog(dir / "still.osc", log.device);
  EXPECT_EQ(back.repairs.Total(), 0) << back.repairs.Summary();
  EXPECT_EQ(back.frames[499].contacts.size(), 2u);
}

TEST(TuioDebounce, AStuckContactThatMovesAgainBeginsAnew) {
  TempDir dir;
  TouchLog log;
  for (int k = 0; k <= 600; ++k) {
    TouchFrame f{k * 0.01, {}};
    if (k < 600) f.contacts.push_back({1, 1.0 + 0.005 * k, 1.0});
    if (k < 400) f.contacts.push_back({2, 4.0, 4.0});                 // silent for 4 s
    if (k >= 400 && k < 500) f.contacts.push_back({2, 4.0 + 0.002 * (k - 399), 4.0});
    log.frames.push_back(f);
  }
  WriteTuioLog(dir / "resume.osc", log);
  const TouchLog back = ReadTuioLog(dir / "resume.osc", log.device);
  EXPECT_EQ(back.repairs.Count("tuio.stuck_contact_cut"), 1) << back.repairs.Summary();
  EXPECT_EQ(back.repairs.Total(), 1) << back.repairs.Summary();
  EXPECT_EQ(Ids(back.frames[0]), (std::vector<int>{1, 2}));
  EXPECT_EQ(Ids(back.frames[1]), (std::vector<int>{1}));
  EXPECT_EQ(Ids(back.frames[399]), (std::vector<int>{1}));
  EXPECT_EQ(Ids(back.frames[400]), (std::vector<int>{1, 2}));
  std::vector<double> begins2;
  for (const TouchEvent& e : back.events)
    if (e.contact_id == 2 && e.phase == TouchPhase::kBegin) begins2.push_back(e.time_s);
  ASSERT_EQ(begins2.size(), 2u);
  EXPECT_NEAR(begins2[1], 4.0, 1e-9);
}

// Hand-made OSC for inputs the writer cannot produce.
std::string OscString(const std::string& s) {
  std::string out = s;
  out.push_back('\0');
  while (out.size() % 4 != 0) out.push_back('\0');
  return out;
}
std::string OscInt(std::int32_t v) {
  const auto u = static_cast<std::uint32_t>(v);
  return {static_cast<char>(u >> 24), static_cast<char>(u >> 16), static_cast<char>(u >> 8),
          static_cast<char>(u)};
}
std::string Bundle(std::uint32_t sec, const std::vector<std::string>& elements) {
  std::string out = OscString("#bundle") + OscInt(static_cast<std::int32_t>(sec)) + OscInt(0);
  for (const std::string& e : elements) out += OscInt(static_cast<std::int32_t>(e.size())) + e;
  return out;
}
std::string Slip(const std::string& packet) { return "\xC0" + packet + "\xC0"; }

std::string WriteValid(const TempDir& dir, const std::string& name, int frames, double t0 = 0.0,
                       int first_fseq = 1) {
  TouchLog log;
  for (int k = 0; k < frames; ++k)
    log.frames.push_back({t0 + 0.01 * k, {{5, 1.0 + 0.01 * k, 1.0}}});
  TuioWriteOptions wo;
  wo.first_fseq = first_fseq;
  WriteTuioLog(dir / name, log, wo);
  return ReadFile(dir / name);
}

void ExpectInputError(const std::filesystem::path& path, std::initializer_list<std::string> parts,
                      const TuioReadOptions& options = {}) {
  std::vector<std::string> fragments = {path.filename().string()};
  fragments.insert(fragments.end(), parts.begin(), parts.end());
  ::handpose::testing::ExpectInputError([&] { ReadTuioLog(path, DeviceGeometry::IPad2(), options); }, fragments);
}

TEST(TuioMalformed, ErrorsNameFilePacketAndExpectation) {
  TempDir dir;
  auto put = [&](const std::string& name, const std::string& bytes) {
    ::handpose::testing::WriteText(dir / name, bytes);
    return dir / name;
  };
  ExpectInputError(put("empty.osc", ""), {"empty file"});
  ExpectInputError(put("garbage.osc", "this is not a touch log at all\n"), {"0xC0"});
  ExpectInputError(put("garbage2.osc", Slip("hello world!")), {"packet 0", "OSC message"});
  ExpectInputError(put("escape.osc", Slip("/ab\xDB\x01")), {"packet 0", "0xDB", "0x01"});

  const std::string valid = WriteValid(dir, "valid.osc", 4);
  // A type tag liblo refuses, and one liblo accepts but TUIO does not.
  std::string bad = valid;
  const auto tag = bad.find(",sifffff");
  ASSERT_NE(tag, std::string::npos);
  bad[tag + 6] = 'Q';
  ExpectInputError(put("badtype.osc", bad), {"packet 0", "liblo"});
  bad[tag + 6] = 'i';
  ExpectInputError(put("badtype2.osc", bad), {"packet 0", ",sifffff", ",sifffif"});
  // A bundle element longer than its bundle.
  std::string big = valid;
  big[1 + 16 + 0] = '\x7F';
  ExpectInputError(put("size.osc", big), {"packet 0", "element size"});
  // A message outside any bundle has no time, unless a frame rate is given.
  const std::string loose = Slip(OscString("/tuio/2Dcur") + OscString(",si") + OscString("alive") + OscInt(3)) +
                            Slip(OscString("/tuio/2Dcur") + OscString(",sifffff") + OscString("set") +
                                 OscInt(3) + std::string(20, '\0')) +
                            Slip(OscString("/tuio/2Dcur") + OscString(",si") + OscString("fseq") + OscInt(7));
  ExpectInputError(put("loose.osc", loose), {"packet 2", "time tag"});
  TuioReadOptions rate;
  rate.fallback_frame_rate_hz = 60.0;
  const TouchLog l = ReadTuioLog(dir / "loose.osc", DeviceGeometry::IPad2(), rate);
  ASSERT_EQ(l.frames.size(), 1u);
  EXPECT_EQ(l.frames[0].contacts.size(), 1u);
  // Only other profiles.
  ExpectInputError(put("blob.osc", Slip(OscString("/tuio/2Dblb") + OscString(",si") + OscString("fseq") + OscInt(1))),
                   {"/tuio/2Dcur frame"});
  // A set far outside [0, 1].
  const std::string set_far = OscString("/tuio/2Dcur") + OscString(",sifffff") + OscString("set") +
                              OscInt(3) + std::string("\x40\x00\x00\x00", 4) + std::string(16, '\0');
  ExpectInputError(put("outside.osc", Slip(Bundle(1, {OscString("/tuio/2Dcur") + OscString(",si") +
                                                          OscString("alive") + OscInt(3),
                                                      set_far,
                                                      OscString("/tuio/2Dcur") + OscString(",si") +
                                                          OscString("fseq") + OscInt(1)}))),
                   {"packet 0", "outside"});
}

TEST(TuioFrames, RedundantFramesKeepStateAndAreCounted) {
  TempDir dir;
  auto msg = [](const std::string& cmd, const std::string& types, const std::string& args) {
    return OscString("/tuio/2Dcur") + OscString("," + types) + OscString(cmd) + args;
  };
  const std::string uv = std::string("\x3F\x00\x00\x00", 4) + std::string("\x3E\x80\x00\x00", 4);  // 0.5, 0.25
  const std::string bytes =
      Slip(Bundle(3000000000, {msg("alive", "si", OscInt(8)),
                               msg("set", "sifffff", OscInt(8) + uv + std::string(12, '\0')),
                               msg("fseq", "si", OscInt(10))})) +
      Slip(Bundle(3000000001, {msg("alive", "si", OscInt(8)), msg("fseq", "si", OscInt(-1))})) +
      Slip(Bundle(3000000002, {msg("alive", "s", ""), msg("fseq", "si", OscInt(11))}));
  ::handpose::testing::WriteText(dir / "red.osc", bytes);
  TuioStats stats;
  const TouchLog log = ReadTuioLog(dir / "red.osc", DeviceGeometry::IPad2(), {}, &stats);
  EXPECT_EQ(stats.redundant_frames, 1);
  EXPECT_EQ(stats.frames, 3);
  EXPECT_EQ(stats.last_fseq, 11);
  EXPECT_FALSE(stats.recorder_wrapped);
  ASSERT_EQ(log.frames.size(), 3u);
  EXPECT_DOUBLE_EQ(log.frames[1].time_s, 1.0);
  ASSERT_EQ(log.frames[1].contacts.size(), 1u);
  EXPECT_DOUBLE_EQ(log.frames[1].contacts[0].x_in, 0.5 * DeviceGeometry::IPad2().width_in);
  EXPECT_DOUBLE_EQ(log.frames[1].contacts[0].y_in, 0.25 * DeviceGeometry::IPad2().height_in);
  EXPECT_TRUE(log.frames[2].contacts.empty());
  EXPECT_EQ(log.events.size(), 2u);  // begin at 0 s, end at 2 s
  EXPECT_DOUBLE_EQ(log.events.back().time_s, 2.0);
}

TEST(TuioMalformed, TruncatedTailIsDroppedAndCounted) {
  TempDir dir;
  const std::string valid = WriteValid(dir, "v.osc", 5);
  ::handpose::testing::WriteText(dir / "cut.osc", valid.substr(0, valid.size() - 30));
  const TouchLog log = ReadTuioLog(dir / "cut.osc", DeviceGeometry::IPad2());
  EXPECT_EQ(log.repairs.Count("tuio.truncated_tail_dropped"), 1);
  EXPECT_EQ(log.frames.size(), 4u);
  // The last complete frame still holds the contact, so it is closed at file end too.
  EXPECT_EQ(log.repairs.Count("tuio.missing_end_closed"), 1);
  TuioReadOptions strict;
  strict.strict = true;
  ExpectInputError(dir / "cut.osc", {"packet 4", "truncated"}, strict);
}

TEST(TuioMalformed, BackwardTimesFailLateFramesAreDropped) {
  TempDir dir;
  const std::string late = WriteValid(dir, "a.osc", 5, 1.0, 1);
  const std::string early = WriteValid(dir, "b.osc", 3, 0.0, 1000);
  ::handpose::testing::WriteText(dir / "back.osc", late + early);
  ExpectInputError(dir / "back.osc", {"packet 5", "backwards"});

  const std::string again = WriteValid(dir, "c.osc", 2, 2.0, 3);  // fseq 3, 4 after 5
  ::handpose::testing::WriteText(dir / "late.osc", late + again);
  const TouchLog log = ReadTuioLog(dir / "late.osc", DeviceGeometry::IPad2());
  EXPECT_EQ(log.repairs.Count("tuio.late_frame_dropped"), 2);
  EXPECT_EQ(log.frames.size(), 5u);
}

}  // namespace HANDPOSE_TEST_FILE_ID
}  // namespace
}  // namespace handpose::io
