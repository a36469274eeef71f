// Tobii Pro Glasses 2 livedata: both real recordings (50 and 100 Hz) against
// SOURCES.md and Python's gzip/json modules; malformed streams built here.
#include <gtest/gtest.h>
#include <zlib.h>

#include <map>
#include <sstream>

#include "handpose/core/error.hpp"
#include "handpose/eyetracking/gaze.hpp"
#include "testing/python_numbers.hpp"
#include "testing/testing.hpp"

namespace handpose::io {
namespace {
namespace HANDPOSE_TEST_FILE_ID {

namespace fs = std::filesystem;

fs::path TobiiDir() { return testing::FixturesDir() / "gaze" / "tobii-glasses2"; }

// Each real stream is parsed once per test binary (they are 1-6.5 MB of JSON).
const GazeRecording& Cached(const std::string& sub) {
  static std::map<std::string, GazeRecording> cache;
  auto it = cache.find(sub);
  if (it == cache.end()) it = cache.emplace(sub, ReadTobiiLivedata(TobiiDir() / sub / "livedata.json.gz")).first;
  return it->second;
}

std::vector<double> Python(const std::string& script) { return testing::PythonNumbers(script); }

void WriteGzip(const fs::path& p, const std::string& text) {
  gzFile f = gzopen(p.c_str(), "wb");
  ASSERT_NE(f, nullptr);
  ASSERT_EQ(gzwrite(f, text.data(), static_cast<unsigned>(text.size())), static_cast<int>(text.size()));
  ASSERT_EQ(gzclose(f), Z_OK);
}

// A synthetic 100 Hz stream: n gaze samples 10 ms apart, with eye packets and
// a vts sync packet, in the real packet layout.
std::string SyntheticLivedata(int n, int invalid_every = 0) {
  std::ostringstream o;
  for (int i = 0; i < n; ++i) {
    const long ts = 1000000 + 10000L * i;
    const int s = invalid_every > 0 && i % invalid_every == 0 ? 1 : 0;
    o << "{\"ts\":" << ts << ",\"s\":0,\"gidx\":" << i << ",\"gd\":[0.0,0.0,1.0],\"eye\":\"left\"}\n";
    o << "{\"ts\":" << ts << ",\"s\":" << s << ",\"gidx\":" << i << ",\"l\":1000,\"gp\":["
      << (s ? 0.0 : 0.1 + 0.001 * i) << "," << (s ? 0.0 : 0.5) << "]}\n";
    o << "{\"ts\":" << ts << ",\"s\":0,\"gidx\":" << i << ",\"gp3\":[1.0,2.0,500.0]}\n";
    if (i == 2) o << "{\"ts\":" << ts << ",\"s\":0,\"vts\":0}\n";
  }
  return o.str();
}

TEST(TobiiGaze, SawtoothHundredHzMatchesSources) {
  HANDPOSE_REQUIRE_FIXTURES();
  const auto& rec = Cached("sawtooth-100Hz");
  EXPECT_EQ(rec.format, GazeFormat::kTobiiLivedata);
  ASSERT_EQ(rec.samples.size(), 9855u);
  EXPECT_EQ(rec.num_valid(), 8391u);
  EXPECT_DOUBLE_EQ(rec.nominal_rate_hz, 100.0);
  // SOURCES.md's 98.9 s spans all packets; the gaze samples span 98.78 s.
  EXPECT_NEAR(rec.duration_s(), 98.8, 0.1);
  EXPECT_EQ(rec.samples.front().frame_index, 5006);
  EXPECT_EQ(rec.samples.back().frame_index, 14860);
  EXPECT_DOUBLE_EQ(rec.samples.front().time_s, 408.365353);
  EXPECT_DOUBLE_EQ(rec.samples.front().position_norm.x(), 0.4731);
  EXPECT_DOUBLE_EQ(rec.samples.front().position_norm.y(), 0.6242);
  ASSERT_TRUE(rec.samples.front().point_3d_mm.has_value());
  EXPECT_DOUBLE_EQ(rec.samples.front().point_3d_mm->z(), 920.87);
  ASSERT_TRUE(rec.samples.front().direction.has_value());
  EXPECT_NEAR(rec.samples.front().direction->norm(), 1.0, 1e-12);
  // Counts equal recording.json's, so the reader logged nothing.
  EXPECT_TRUE(rec.repair_log.empty()) << rec.repair_log.front();
  EXPECT_NE(rec.clock.origin.find("TG02H-010107344703"), std::string::npos);
  // Invalid samples carry no position.
  for (const auto& s : rec.samples) {
    if (!s.valid) {
      EXPECT_TRUE(std::isnan(s.position_norm.x()));
      break;
    }
  }
  ASSERT_EQ(rec.video_sync.size(), 154u);
  const auto& sync = rec.video_sync[1];
  EXPECT_DOUBLE_EQ(sync.time_s, 409.564680);
  EXPECT_DOUBLE_EQ(sync.video_time_s, 0.639615);
  EXPECT_NEAR(VideoTimeFromDeviceTime(rec, sync.time_s + 0.1), 0.739615, 1e-9);
  EXPECT_NEAR(DeviceTimeFromVideoTime(rec, 0.739615), sync.time_s + 0.1, 1e-9);
}

TEST(TobiiGaze, DemoFiftyHzMatchesSources) {
  HANDPOSE_REQUIRE_FIXTURES();
  const auto rec = ReadGaze(TobiiDir() / "glassesviewer-demo");  // folder dispatch
  ASSERT_EQ(rec.samples.size(), 1424u);
  EXPECT_EQ(rec.num_valid(), 1331u);  // recording.json rec_et_valid_samples
  EXPECT_DOUBLE_EQ(rec.nominal_rate_hz, 50.0);
  EXPECT_NEAR(rec.duration_s(), 28.8, 0.1);
  EXPECT_EQ(rec.video_sync.size(), 44u);
  EXPECT_TRUE(rec.repair_log.empty());
}

TEST(TobiiGaze, AgreesWithPythonGzipJson) {
  HANDPOSE_REQUIRE_FIXTURES();
  HANDPOSE_REQUIRE_PYTHON_MODULE("gzip");
  for (const char* sub : {"sawtooth-100Hz", "glassesviewer-demo"}) {
    const fs::path p = TobiiDir() / sub / "livedata.json.gz";
    const auto ref = Python(
        "import gzip, json\n"
        "gp = [o for o in map(json.loads, gzip.open('" + p.string() + "', 'rt')) if 'gp' in o]\n"
        "gp.sort(key=lambda o: o['gidx'])\n"
        "v = [o for o in gp if o['s'] == 0]\n"
        "print(len(gp), len(v), repr((gp[-1]['ts'] - gp[0]['ts']) / 1e6), repr(sum(o['gp'][0] for o in v)),"
        " repr(sum(o['gp'][1] for o in v)))\n");
    ASSERT_EQ(ref.size(), 5u);
    const auto& rec = Cached(sub);
    EXPECT_EQ(rec.samples.size(), static_cast<std::size_t>(ref[0])) << sub;
    EXPECT_EQ(rec.num_valid(), static_cast<std::size_t>(ref[1])) << sub;
    EXPECT_NEAR(rec.duration_s(), ref[2], 1e-9) << sub;
    double sx = 0, sy = 0;
    for (const auto& s : rec.samples) {
      if (!s.valid) continue;
      sx += s.position_norm.x();
      sy += s.position_norm.y();
    }
    EXPECT_NEAR(sx, ref[3], 1e-8) << sub;
    EXPECT_NEAR(sy, ref[4], 1e-8) << sub;
  }
}

void ExpectError(const fs::path& p, const std::string& needle1, const std::string& needle2,
                 const GazeReadOptions& o = {}) {
  testing::ExpectInputError([&] { ReadTobiiLivedata(p, o); }, {p.string(), needle1, needle2});
}

TEST(TobiiGaze, SyntheticStreamAndMetadataChecks) {
  testing::TempDir tmp;
  WriteGzip(tmp / "livedata.json.gz", SyntheticLivedata(200, 10));
  auto rec = ReadTobiiLivedata(tmp / "livedata.json.gz");
  ASSERT_EQ(rec.samples.size(), 200u);
  EXPECT_EQ(rec.num_valid(), 180u);
  EXPECT_DOUBLE_EQ(rec.nominal_rate_hz, 100.0);
  EXPECT_DOUBLE_EQ(rec.samples[1].position_norm.x(), 0.101);
  ASSERT_EQ(rec.video_sync.size(), 1u);
  EXPECT_NEAR(VideoTimeFromDeviceTime(rec, 1.0), -0.02, 1e-12);  // before the first sync packet

  // Metadata that implies 50 Hz for a 100 Hz stream is refused.
  testing::WriteText(tmp / "recording.json", R"({"rec_segments": 1, "rec_et_samples": 200, "rec_et_valid_samples": 180})");
  testing::WriteText(tmp / "segment.json", R"({"seg_length_us": 4000000})");
  ExpectError(tmp / "livedata.json.gz", "matching the metadata", "100 Hz");
  // Consistent metadata, but a wrong valid count: accepted and logged.
  testing::WriteText(tmp / "segment.json", R"({"seg_length_us": 2000000})");
  testing::WriteText(tmp / "recording.json", R"({"rec_segments": 1, "rec_et_samples": 200, "rec_et_valid_samples": 170})");
  rec = ReadTobiiLivedata(tmp / "livedata.json.gz");
  ASSERT_EQ(rec.repair_log.size(), 1u);
  EXPECT_NE(rec.repair_log[0].find("rec_et_valid_samples = 170"), std::string::npos);
}

TEST(TobiiGaze, MalformedStreams) {
  testing::TempDir tmp;
  const std::string good = SyntheticLivedata(100);
  // Truncated gzip: the bytes of a good file cut short.
  WriteGzip(tmp / "full.json.gz", good);
  const std::string bytes = testing::ReadText(tmp / "full.json.gz");
  testing::WriteText(tmp / "truncated.json.gz", bytes.substr(0, bytes.size() / 2));
  ExpectError(tmp / "truncated.json.gz", "complete gzip stream", "decompressed bytes");
  // A broken JSON line names its line number.
  std::string bad = good;
  bad.insert(bad.find('\n') + 1, "{\"ts\":1000000,\"s\":0,\"gidx\":0,\"gp\":[0.1,\n");
  WriteGzip(tmp / "badline.json.gz", bad);
  ExpectError(tmp / "badline.json.gz", "line 2", "one JSON object per line");
  // Missing ts.
  WriteGzip(tmp / "nots.json.gz", "{\"s\":0,\"gidx\":0,\"gp\":[0.1,0.2]}\n");
  ExpectError(tmp / "nots.json.gz", "line 1", "integer 'ts' and 's'");
  // Two gp packets for one gidx.
  WriteGzip(tmp / "dup.json.gz", good + "{\"ts\":9000000,\"s\":0,\"gidx\":5,\"gp\":[0.1,0.2]}\n");
  ExpectError(tmp / "dup.json.gz", "one gp packet per gidx 5", "first at line");
  // Timestamps going backwards in gidx order.
  std::string back = SyntheticLivedata(50);
  back += "{\"ts\":1000500,\"s\":0,\"gidx\":50,\"gp\":[0.1,0.2]}\n";
  WriteGzip(tmp / "back.json.gz", back);
  ExpectError(tmp / "back.json.gz", "gidx 50", "do not go backwards");
  // All samples invalid.
  WriteGzip(tmp / "invalid.json.gz", SyntheticLivedata(20, 1));
  ExpectError(tmp / "invalid.json.gz", "at least one valid gaze sample", "none of 20");
  // Not a Tobii rate.
  std::ostringstream slow;
  for (int i = 0; i < 20; ++i) slow << "{\"ts\":" << 1000000 + 33333 * i << ",\"s\":0,\"gidx\":" << i << ",\"gp\":[0.5,0.5]}\n";
  WriteGzip(tmp / "slow.json.gz", slow.str());
  ExpectError(tmp / "slow.json.gz", "50 Hz or 100 Hz", "33.33 ms");
  // Plain, uncompressed livedata.json is read too.
  testing::WriteText(tmp / "plain" / "livedata.json", good);
  EXPECT_EQ(ReadGaze(tmp / "plain").samples.size(), 100u);
}

}  // namespace HANDPOSE_TEST_FILE_ID
}  // namespace
}  // namespace handpose::io
