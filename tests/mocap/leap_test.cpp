// Leap Motion recordings: both real fixtures against SOURCES.md and Python's
// json module; the 24-D hand vector of thesis §7.2; malformed inputs.
#include "handpose/mocap/leap.hpp"

#include <gtest/gtest.h>

#include <sstream>

#include "handpose/core/error.hpp"
#include "testing/python_numbers.hpp"
#include "testing/testing.hpp"

namespace handpose::io {
namespace {
namespace HANDPOSE_TEST_FILE_ID {

namespace fs = std::filesystem;

fs::path Dir() { return testing::FixturesDir() / "hand-skeleton"; }

const LeapRecording& Brian() {  // 3.9 MB of JSON: parsed once per binary
  static const LeapRecording rec = ReadLeapRecording(Dir() / "leapjs_playback_brian.json");
  return rec;
}

std::vector<double> Python(const std::string& script) { return testing::PythonNumbers(script); }

TEST(Leap, PlaybackFixtureMatchesSources) {
  HANDPOSE_REQUIRE_FIXTURES();
  const auto& rec = Brian();
  EXPECT_EQ(rec.format, LeapFormat::kPlayback);
  EXPECT_EQ(rec.name, "brian");
  ASSERT_EQ(rec.frames.size(), 500u);
  EXPECT_NEAR(rec.duration_s(), 4.4, 0.05);
  EXPECT_EQ(rec.num_missing(), 0u);
  const LeapFrame& f = rec.frames[0];
  EXPECT_EQ(f.id, 134341);
  EXPECT_DOUBLE_EQ(f.time_s, 101967.716657);
  ASSERT_EQ(f.hands.size(), 1u);
  const LeapHand& h = f.hands[0];
  EXPECT_EQ(h.side, HandSide::kRight);
  ASSERT_TRUE(h.palm_mm.has_value());
  EXPECT_DOUBLE_EQ(h.palm_mm->x(), 37.783);
  ASSERT_EQ(h.fingers.size(), 5u);
  const LeapFinger* thumb = h.Finger(FingerType::kThumb);
  ASSERT_NE(thumb, nullptr);
  EXPECT_DOUBLE_EQ(thumb->tip_mm.x(), -65.9237);
  ASSERT_TRUE(thumb->mcp_mm.has_value());
  EXPECT_DOUBLE_EQ(thumb->mcp_mm->y(), 179.277);
  // No wrist in the file: derived, and it lies behind the palm along -direction.
  ASSERT_TRUE(h.wrist_mm.has_value());
  EXPECT_TRUE(h.wrist_derived);
  EXPECT_LT((*h.wrist_mm - *h.palm_mm).dot(*h.direction), 0.0);
  const auto v = Leap24DVector(f);
  ASSERT_TRUE(v.has_value());
  EXPECT_DOUBLE_EQ((*v)[3], 37.783);
  EXPECT_DOUBLE_EQ((*v)[4], 212.167);
  EXPECT_NEAR((*v)[6] - (*v)[3], h.palm_normal->x(), 1e-12);  // palm + 1 mm * unit normal
  EXPECT_DOUBLE_EQ((*v)[9], -65.9237);   // thumb tip
  EXPECT_DOUBLE_EQ((*v)[12], -10.6324);  // index tip
  Leap24DOptions far;
  far.normal_offset_mm = 1000;
  EXPECT_NEAR((*Leap24DVector(f, far))[7] - 212.167, 1000 * -0.576031 / Eigen::Vector3d(-0.141791, -0.576031, -0.805036).norm(),
              1e-9);
  Leap24DOptions left;
  left.prefer = HandSide::kLeft;
  EXPECT_FALSE(Leap24DVector(f, left).has_value());  // only a right hand is tracked
}

TEST(Leap, PlaybackAgreesWithPythonJson) {
  HANDPOSE_REQUIRE_FIXTURES();
  HANDPOSE_REQUIRE_PYTHON_MODULE("json");
  const fs::path p = Dir() / "leapjs_playback_brian.json";
  // Independent reading and wrist construction (palm centre midway between
  // wrist and middle MCP along the hand direction), summed over all frames.
  const auto ref = Python(
      "import json, math\n"
      "fr = [f[0] for f in json.load(open('" + p.string() + "'))['frames']]\n"
      "acc = [0.0] * 24\n"
      "for f in fr:\n"
      "  h = f['hands'][0]; P = h['palmPosition']; N = h['palmNormal']; D = h['direction']\n"
      "  n = math.sqrt(sum(x * x for x in N)); d = math.sqrt(sum(x * x for x in D))\n"
      "  D = [x / d for x in D]\n"
      "  tips = {p['type']: p for p in f['pointables']}\n"
      "  M = tips[2]['mcpPosition']\n"
      "  a = sum((M[i] - P[i]) * D[i] for i in range(3))\n"
      "  W = [P[i] - a * D[i] for i in range(3)]\n"
      "  vec = W + P + [P[i] + N[i] / n for i in range(3)]\n"
      "  for t in range(5): vec += tips[t]['tipPosition']\n"
      "  acc = [acc[i] + vec[i] for i in range(24)]\n"
      "print(len(fr), repr((fr[-1]['timestamp'] - fr[0]['timestamp']) / 1e6), ' '.join(repr(x) for x in acc))\n");
  ASSERT_EQ(ref.size(), 26u);
  const auto& rec = Brian();
  EXPECT_EQ(rec.frames.size(), static_cast<std::size_t>(ref[0]));
  EXPECT_NEAR(rec.duration_s(), ref[1], 1e-9);
  std::array<double, 24> acc{};
  for (const auto& f : rec.frames) {
    const auto v = Leap24DVector(f);
    ASSERT_TRUE(v.has_value()) << "frame " << f.id;
    for (int i = 0; i < 24; ++i) acc[i] += (*v)[i];
  }
  for (int i = 0; i < 24; ++i) EXPECT_NEAR(acc[i], ref[2 + i], 1e-6) << "component " << i;
}

TEST(Leap, WebVisualizerFixtureMatchesSourcesAndPython) {
  HANDPOSE_REQUIRE_FIXTURES();
  const fs::path p = Dir() / "leapwebvisualizer_recording.json";
  const auto rec = ReadLeapRecording(p);
  EXPECT_EQ(rec.format, LeapFormat::kWebVisualizer);
  ASSERT_EQ(rec.frames.size(), 1912u);
  EXPECT_EQ(rec.non_frame_lines, 2u);
  EXPECT_EQ(rec.frames.size() - rec.frames_without_hand, 1774u);
  EXPECT_NEAR(rec.duration_s(), 17.8, 0.05);
  std::size_t with_palm = 0, vectors = 0;
  for (const auto& f : rec.frames) {
    with_palm += !f.missing();
    vectors += Leap24DVector(f).has_value();
  }
  EXPECT_EQ(vectors, 0u);  // fingers are unlabelled in this schema
  EXPECT_EQ(rec.frames[2].line, 5u);  // after the two state lines
  HANDPOSE_REQUIRE_PYTHON_MODULE("json");
  const auto ref = Python(
      "import json\n"
      "o = [json.loads(l) for l in open('" + p.string() + "') if l.strip()]\n"
      "fr = [x['frame'] for x in o if x['state'] == 'frame']\n"
      "hand = sum(1 for f in fr if f['hands'])\n"
      "palm = sum(1 for f in fr if any(h.get('palm') for h in f['hands']))\n"
      "print(len(fr), hand, palm, repr((fr[-1]['timestamp'] - fr[0]['timestamp']) / 1e6))\n");
  ASSERT_EQ(ref.size(), 4u);
  EXPECT_EQ(rec.frames.size(), static_cast<std::size_t>(ref[0]));
  EXPECT_EQ(rec.frames.size() - rec.frames_without_hand, static_cast<std::size_t>(ref[1]));
  EXPECT_EQ(with_palm, static_cast<std::size_t>(ref[2]));
  EXPECT_EQ(rec.num_missing(), rec.frames.size() - with_palm);
  EXPECT_NEAR(rec.duration_s(), ref[3], 1e-9);
}

void ExpectError(const fs::path& p, const std::string& n1, const std::string& n2) {
  testing::ExpectInputError([&] { ReadLeapRecording(p); }, {p.string(), n1, n2});
}

TEST(Leap, MalformedRecordings) {
  testing::TempDir tmp;
  const std::string frame1 = R"({"state": "frame", "frame": {"timestamp": 2000, "id": 2, "hands": []}})";
  testing::WriteText(tmp / "badline.json", std::string(R"({"state": "connected"})") + "\n" + frame1 + "\n{\"state\": \"frame\", \"frame\": {\n");
  ExpectError(tmp / "badline.json", "line 3", "one JSON object per line");
  testing::WriteText(tmp / "back.json", frame1 + "\n" +
                                            R"({"state": "frame", "frame": {"timestamp": 1000, "id": 3, "hands": []}})" + "\n");
  ExpectError(tmp / "back.json", "line 2", "do not go backwards");
  testing::WriteText(tmp / "vec.json", R"({"state": "frame", "frame": {"timestamp": 1, "hands": [{"palm": {"position": {"x": 1, "y": 2}}, "normal": null, "fingers": []}]}})" "\n");
  ExpectError(tmp / "vec.json", "line 1", "'position'");
  testing::WriteText(tmp / "packed.json", R"({"frames": [[134341, 1.0, 2.0]]})");
  ExpectError(tmp / "packed.json", "frame 0", "packed");
  testing::WriteText(tmp / "hand.json",
                     R"({"frames": [{"timestamp": 1, "hands": [], "pointables": [{"handId": 7, "type": 1, "tipPosition": [0, 0, 0]}]}]})");
  ExpectError(tmp / "hand.json", "frame 0", "handId 7");
  testing::WriteText(tmp / "nots.json", R"({"frames": [{"hands": []}]})");
  ExpectError(tmp / "nots.json", "frame 0", "timestamp");
  testing::WriteText(tmp / "notjson.json", "{\"frames\": [");
  ExpectError(tmp / "notjson.json", "leapjs-playback", "parse");
  EXPECT_THROW(ReadLeapRecording(tmp / "missing.json"), IoError);
}

TEST(Leap, HandSelectionAndWristFromFile) {
  testing::TempDir tmp;
  // Two hands; the right one carries an explicit wrist and all five fingers.
  std::string pointables;
  for (int t = 0; t < 5; ++t) {
    pointables += (t ? "," : "") + std::string("{\"handId\": 2, \"type\": ") + std::to_string(t) +
                  ", \"tipPosition\": [" + std::to_string(10 * t) + ", 0, 0]}";
  }
  testing::WriteText(tmp / "two.json",
                     "{\"frames\": [{\"timestamp\": 5000000, \"id\": 1, \"hands\": ["
                     "{\"id\": 1, \"type\": \"left\", \"palmPosition\": [-50, 200, 0], \"palmNormal\": [0, -1, 0], "
                     "\"direction\": [0, 0, -1]},"
                     "{\"id\": 2, \"type\": \"right\", \"palmPosition\": [50, 200, 0], \"palmNormal\": [0, -2, 0], "
                     "\"direction\": [0, 0, -1], \"wrist\": [50, 190, 60]}], \"pointables\": [" +
                         pointables + "]}]}");
  const auto rec = ReadLeapRecording(tmp / "two.json");
  const auto v = Leap24DVector(rec.frames[0]);
  ASSERT_TRUE(v.has_value());
  const std::array<double, 24> expected = {50, 190, 60, 50, 200, 0, 50, 199, 0, 0,  0, 0,
                                           10, 0,   0,  20, 0,   0, 30, 0,   0, 40, 0, 0};
  EXPECT_EQ(*v, expected);
  EXPECT_FALSE(rec.frames[0].hands[1].wrist_derived);
  Leap24DOptions left;
  left.prefer = HandSide::kLeft;
  EXPECT_FALSE(Leap24DVector(rec.frames[0], left).has_value());  // left hand has no wrist or fingers
}

}  // namespace HANDPOSE_TEST_FILE_ID
}  // namespace
}  // namespace handpose::io
