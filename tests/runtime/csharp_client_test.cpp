// The C# binding (bindings/csharp) in a real .NET runtime, Debian's Mono: the console client
// csharp_client.cs (built by mcs) streams an estimation model exported by handpose-export
// (trained by handpose-fit on a simulated session synchronised by handpose-sync) over the
// test session's touch frames with their contact ids, and a VR grasp predictor over VR
// samples; every output must equal the C++ runtime's in this process bit for bit. Bad input
// from C# must give the managed exception of the runtime's status with the runtime's own
// message; the per-frame path must allocate nothing on the managed heap; the binding must
// declare every hp_* function of the header.
#include <cmath>
#include <cstring>
#include <fstream>
#include <map>
#include <random>
#include <sstream>

#include <gtest/gtest.h>

#include "handpose/estimation/session_file.hpp"
#include "handpose/eval/class_grouping.hpp"
#include "handpose/io/grasp_samples.hpp"
#include "handpose/runtime/estimation_model.hpp"
#include "handpose/runtime/streaming_estimator.hpp"
#include "handpose/runtime/streaming_predictor.hpp"
#include "handpose_runtime.h"
#include "synthetic_grasp_model.hpp"
#include "testing/testing.hpp"

namespace handpose::runtime {
namespace {
namespace HANDPOSE_TEST_FILE_ID {

namespace fs = std::filesystem;

#define HANDPOSE_REQUIRE_MONO()                                                                        \
  do {                                                                                                 \
    if (std::string(HANDPOSE_MONO).empty() || std::string(HANDPOSE_CSHARP_CLIENT).empty())             \
      GTEST_SKIP() << "mono / mcs not found at configure time (scripts/install-deps installs "        \
                      "mono-mcs and mono-runtime); skipping";                                          \
    if (kSanitized) GTEST_SKIP() << "sanitizer build: mono cannot load the instrumented library";      \
  } while (0)

#ifdef HANDPOSE_SANITIZED_BUILD
constexpr bool kSanitized = true;
#else
constexpr bool kSanitized = false;
#endif

testing::ProcessResult RunClient(const std::vector<std::string>& args) {
  std::vector<std::string> argv = {"/usr/bin/env", std::string("LD_LIBRARY_PATH=") + HANDPOSE_CSHARP_NATIVE_DIR,
                                   HANDPOSE_MONO, "--debug", HANDPOSE_CSHARP_CLIENT};
  argv.insert(argv.end(), args.begin(), args.end());
  return testing::RunProcess(argv);
}

template <typename T>
void Put(std::ofstream& out, T v) {
  out.write(reinterpret_cast<const char*>(&v), sizeof(T));
}

class Reader {
 public:
  explicit Reader(const fs::path& path) : in_(path, std::ios::binary) {}
  template <typename T>
  T Get() {
    T v{};
    in_.read(reinterpret_cast<char*>(&v), sizeof(T));
    if (!in_) throw std::runtime_error("client output ended early");
    return v;
  }
  bool AtEnd() { return in_.peek() == std::char_traits<char>::eof(); }

 private:
  std::ifstream in_;
};

// A simulated estimation experiment through the real tools, as a user runs them.
struct Exported {
  testing::TempDir dir;
  fs::path model;
  std::vector<std::vector<Contact>> frames;  // test session, contacts sorted by x, device ids
  std::string skip;                          // why the pipeline could not run
};

const Exported& GetExported() {
  static Exported* e = [] {
    auto* x = new Exported;
    if (!fs::exists(testing::BinDir() / "handpose-export")) {
      x->skip = "handpose-export not built (-DHANDPOSE_WITH_TORCH=OFF)";
      return x;
    }
    const std::string sim = (x->dir / "sim").string();
    auto run = [&](const std::string& app, const std::vector<std::string>& args) {
      const auto r = testing::RunApp(app, args);
      if (r.exit_code != 0) throw std::runtime_error(app + " failed: " + r.err);
    };
    run("handpose-synth", {"estimation", "--seed", "5", "--scale", "0.15", "--out", sim, "--quiet"});
    run("handpose-sync", {sim + "/train", "--out", (x->dir / "train.h5").string(), "--quiet"});
    run("handpose-sync", {sim + "/test", "--out", (x->dir / "test.h5").string(), "--quiet"});
    run("handpose-fit", {"--data", (x->dir / "train.h5").string(), "--encoding", "quadratic", "--out",
                         (x->dir / "quadratic.h5").string(), "--quiet"});
    x->model = x->dir / "quadratic.hprt";
    run("handpose-export", {"--model", (x->dir / "quadratic.h5").string(), "--format", "runtime", "--out",
                            x->model.string(), "--quiet"});
    const estimation::TrainingSet test = estimation::ReadSession(x->dir / "test.h5");
    for (int i = 0; i < test.size(); ++i) {
      std::vector<int> down;
      for (int k = 0; k < estimation::kFingers; ++k)
        if (test.touches[i].down(k)) down.push_back(k);
      // Sorted by position: the order carries no finger identity.
      std::stable_sort(down.begin(), down.end(), [&](int a, int b) {
        return test.touches[i].position_in(a, 0) < test.touches[i].position_in(b, 0);
      });
      std::vector<Contact> f;
      for (int k : down) f.push_back({test.contact_ids[i][k], test.touches[i].position_in(k, 0), test.touches[i].position_in(k, 1)});
      x->frames.push_back(f);
    }
    return x;
  }();
  return *e;
}

struct EstimationComparison {
  int ok = 0, relabels = 0, relabels_mid_trial = 0, pose_mismatch = 0, info_mismatch = 0;
  bool complete = false;
};

// Runs the C# client with `csharp_model` over the session's frames (a reset before frame
// reset_at) and compares every frame with the C++ runtime on the exported model.
EstimationComparison CompareEstimation(const Exported& e, const fs::path& csharp_model, const fs::path& dir,
                                       std::size_t reset_at) {
  EstimationComparison c;
  {
    std::ofstream out(dir / "frames.bin", std::ios::binary);
    for (std::size_t i = 0; i < e.frames.size(); ++i) {
      if (i == reset_at) Put<std::int32_t>(out, -1);
      Put<std::int32_t>(out, static_cast<std::int32_t>(e.frames[i].size()));
      for (const auto& k : e.frames[i]) {
        Put<std::int64_t>(out, k.id);
        Put<double>(out, k.x);
        Put<double>(out, k.y);
      }
    }
  }
  const auto r = RunClient({"estimate", csharp_model.string(), (dir / "frames.bin").string(), (dir / "out.bin").string()});
  EXPECT_EQ(r.exit_code, 0) << r.out << r.err;
  if (r.exit_code != 0) return c;
  StreamingEstimator cxx(std::make_shared<const EstimationModel>(EstimationModelData::FromFile(ReadRuntimeFile(e.model.string()))));
  const int n = cxx.model().num_dofs();
  Reader in(dir / "out.bin");
  EXPECT_EQ(in.Get<std::int32_t>(), n);
  std::vector<double> pose(static_cast<std::size_t>(n), 0.0);
  for (std::size_t i = 0; i < e.frames.size(); ++i) {
    if (i == reset_at) cxx.Reset();
    const auto& f = e.frames[i];
    FrameInfo info;
    const Status s = cxx.Update(f.data(), static_cast<int>(f.size()), pose.data(), &info);
    const int status = in.Get<std::int32_t>();
    const int num = in.Get<std::int32_t>(), relabelled = in.Get<std::int32_t>(), candidates = in.Get<std::int32_t>(),
              since = in.Get<std::int32_t>();
    const double confidence = in.Get<double>(), distance = in.Get<double>();
    if (status != static_cast<int>(s) || num != info.num_contacts || relabelled != (info.relabelled ? 1 : 0) ||
        candidates != info.candidates || since != info.frames_since_relabel ||
        std::memcmp(&confidence, &info.confidence, sizeof(double)) != 0 ||
        std::memcmp(&distance, &info.label_distance_sq, sizeof(double)) != 0)
      ++c.info_mismatch;
    for (int k = 0; k < 5; ++k)
      if (in.Get<std::int32_t>() != info.finger[std::size_t(k)]) ++c.info_mismatch;
    for (int d = 0; d < n; ++d) {
      const double v = in.Get<double>();
      if (std::memcmp(&v, &pose[std::size_t(d)], sizeof(double)) != 0) ++c.pose_mismatch;
    }
    if (s == Status::kOk) ++c.ok;
    if (info.relabelled) {
      ++c.relabels;
      if (i > 0 && i != reset_at && !e.frames[i - 1].empty()) ++c.relabels_mid_trial;
    }
  }
  c.complete = in.AtEnd();
  return c;
}

TEST(CSharpClient, EstimatesLikeTheCxxRuntimeOnAnExportedModel) {
  HANDPOSE_REQUIRE_MONO();
  const Exported& e = GetExported();
  if (!e.skip.empty()) GTEST_SKIP() << e.skip;
  testing::TempDir dir;
  // A reset halfway: the labels are forgotten, the next frame relabels.
  const std::size_t reset_at = e.frames.size() / 2;
  const EstimationComparison c = CompareEstimation(e, e.model, dir.path(), reset_at);
  EXPECT_TRUE(c.complete);
  EXPECT_EQ(c.pose_mismatch, 0);
  EXPECT_EQ(c.info_mismatch, 0);
  EXPECT_GT(c.ok, 100);
  // Labels are recomputed where the data bring a new contact id (not only after empty frames).
  EXPECT_GT(c.relabels_mid_trial, 3) << c.relabels << " relabels";
  EXPECT_LT(c.relabels, c.ok / 2);
  std::cout << "[ csharp ] " << e.frames.size() << " frames, " << c.ok << " poses, " << c.relabels << " relabels ("
            << c.relabels_mid_trial << " on a new contact within a touch sequence)\n";
  // The comparison sees a difference of one ulp-scale change: the same model with one
  // coefficient of DOF 10 changed by 1e-12 relative gives other poses.
  EstimationModelData changed = EstimationModelData::FromFile(ReadRuntimeFile(e.model.string()));
  changed.coefficients(10, 0) *= 1.0 + 1e-12;
  WriteRuntimeFile((dir / "changed.hprt").string(), changed.ToFile());
  const EstimationComparison control = CompareEstimation(e, dir / "changed.hprt", dir.path(), reset_at);
  EXPECT_TRUE(control.complete);
  EXPECT_GE(control.pose_mismatch, c.ok) << "a changed model must change DOF 10 in every posed frame";
}

GraspModelData VrModel() {
  // The VR network's input layout (hand 24 + gaze 3, mm), two LSTM layers, grasp templates.
  GraspModelData m = test::MakeGraspModel(31, 27, 10, 2, 6, false, true);
  m.channel_names.clear();
  for (int p = 0; p < 8; ++p)
    for (const char* a : {"x", "y", "z"}) m.channel_names.push_back("hand_p" + std::to_string(p) + "_" + a + "_mm");
  for (const char* a : {"x", "y", "z"}) m.channel_names.push_back(std::string("gaze_") + a + "_mm");
  return m;
}

TEST(CSharpClient, PredictsLikeTheCxxRuntimeWindowedAndStreaming) {
  HANDPOSE_REQUIRE_MONO();
  testing::TempDir dir;
  const GraspModelData data = VrModel();
  WriteRuntimeFile((dir / "vr.hprt").string(), data.ToFile());
  const auto samples = test::RandomSamples(data, 40, 9);
  {
    std::ofstream out(dir / "samples.bin", std::ios::binary);
    for (std::size_t i = 0; i < samples.size(); ++i) {
      if (i == 25) Put<std::int32_t>(out, -1);  // a new trial
      if (i == 10) {  // a refused sample (NaN in a used channel): the state must stay as it was
        Put<std::int32_t>(out, 27);
        for (int c = 0; c < 27; ++c) Put<float>(out, c == 4 ? std::nanf("") : 1.0f);
      }
      Put<std::int32_t>(out, 27);
      for (float v : samples[i]) Put<float>(out, v);
    }
  }
  for (const char* mode : {"windowed", "streaming"}) {
    const auto r = RunClient({"predict", (dir / "vr.hprt").string(), mode, (dir / "samples.bin").string(),
                              (dir / "out.bin").string()});
    ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
    StreamingPredictor cxx(std::make_shared<const GraspModel>(data),
                           std::string(mode) == "windowed" ? PredictionMode::kWindowed : PredictionMode::kStreaming);
    Reader in(dir / "out.bin");
    int frames = 0, mismatches = 0, refused = 0;
    std::vector<std::vector<float>> trial;
    double worst_vs_reference = 0;
    auto frame = [&](const std::vector<float>& s) {
      float like[3] = {};
      const Status st = cxx.Update(s.data(), 27, like);
      double pose[3] = {};
      if (st == Status::kOk) cxx.GraspPose(pose);
      EXPECT_EQ(in.Get<std::int32_t>(), static_cast<int>(st)) << mode << " frame " << frames;
      for (int c = 0; c < 3; ++c) {
        const float v = in.Get<float>();
        if (st == Status::kOk && std::memcmp(&v, &like[c], sizeof(float)) != 0) ++mismatches;
      }
      const int best = in.Get<std::int32_t>();
      if (st == Status::kOk) {
        EXPECT_EQ(best, int(std::max_element(like, like + 3) - like));
      }
      for (int d = 0; d < 3; ++d) {
        const double v = in.Get<double>();
        if (st == Status::kOk && std::memcmp(&v, &pose[d], sizeof(double)) != 0) ++mismatches;
      }
      if (st != Status::kOk) {
        ++refused;
        return;
      }
      trial.push_back(s);
      // Independent check of what both sides computed: the float64 reference network.
      const int begin = std::string(mode) == "windowed" ? std::max(0, int(trial.size()) - data.sequence_length) : 0;
      const auto ref = test::ReferenceLikelihoods(data, {trial.begin() + begin, trial.end()});
      for (int c = 0; c < 3; ++c) worst_vs_reference = std::max(worst_vs_reference, std::abs(ref[std::size_t(c)] - like[c]));
      ++frames;
    };
    for (std::size_t i = 0; i < samples.size(); ++i) {
      if (i == 25) {
        cxx.Reset();
        trial.clear();
      }
      if (i == 10) {
        std::vector<float> bad(27, 1.0f);
        bad[4] = std::nanf("");
        frame(bad);
      }
      frame(samples[i]);
    }
    EXPECT_TRUE(in.AtEnd());
    EXPECT_EQ(frames, 40);
    EXPECT_EQ(refused, 1);
    EXPECT_EQ(mismatches, 0) << mode;
    EXPECT_LT(worst_vs_reference, 1e-5) << mode;
  }
}

// A VR network trained and exported by the tools (handpose-synth grasp --experiment vr ->
// handpose-analyze prepare-vr per recording -> one sample file -> handpose-train vr-combined,
// tiny and briefly: the weights only have to be real -> handpose-export with grasp templates),
// streamed over the simulated recordings' own VR rows, a reset at every trial start.
TEST(CSharpClient, PredictsLikeTheCxxRuntimeOnAnExportedVrNetwork) {
  HANDPOSE_REQUIRE_MONO();
  if (!fs::exists(testing::BinDir() / "handpose-train") || !fs::exists(testing::BinDir() / "handpose-export"))
    GTEST_SKIP() << "handpose-train / handpose-export not built (-DHANDPOSE_WITH_TORCH=OFF)";
  testing::TempDir dir;
  auto run = [&](const std::string& app, const std::vector<std::string>& args) {
    const auto r = testing::RunApp(app, args);
    ASSERT_EQ(r.exit_code, 0) << app << ": " << r.err;
  };
  run("handpose-synth", {"grasp", "--experiment", "vr", "--scale", "0.02", "--seed", "3", "--out", (dir / "rec").string(), "--quiet"});
  std::vector<io::GraspSamples> parts;
  for (const auto& e : fs::directory_iterator(dir / "rec")) {
    if (!fs::exists(e.path() / "recording.toml")) continue;
    const auto out = dir / ("samples-" + e.path().filename().string() + ".h5");
    run("handpose-analyze", {"prepare-vr", e.path().string(), "--out", out.string(), "--quiet"});
    parts.push_back(io::ReadGraspSamples(out));
  }
  ASSERT_GE(parts.size(), 4u);
  std::sort(parts.begin(), parts.end(), [](const auto& a, const auto& b) { return a.trial_names < b.trial_names; });
  // handpose-train needs every class it is told about: the classes of these few recordings.
  const io::GraspSamples all = eval::DropRareClasses(io::Concatenate(parts), 1);
  ASSERT_TRUE(all.has_vr());
  io::WriteGraspSamples(dir / "vr.h5", all);
  run("handpose-train", {"--data", (dir / "vr.h5").string(), "--network", "vr-combined", "--out", (dir / "model").string(),
                         "--epochs", "1", "--lstm-hidden", "12", "--sequence-length", "8", "--dense", "8", "--quiet"});
  std::ostringstream templates;
  templates << "dof_names = ['root_rz', 'index_mcp_ry', 'thumb_cmc_ry']\nwraps = [1, 0, 0]\n[poses]\n";
  for (std::size_t c = 0; c < all.class_names.size(); ++c)
    templates << all.class_names[c] << " = [" << 0.9 * double(c) - 2.0 << ", " << 0.2 * double(c) << ", " << 0.5 - 0.1 * double(c) << "]\n";
  testing::WriteText(dir / "templates.toml", templates.str());
  run("handpose-export", {"--model", (dir / "model").string(), "--checkpoint", "last", "--out", (dir / "vr.hprt").string(),
                          "--grasp-templates", (dir / "templates.toml").string(), "--quiet"});
  const GraspModelData data = GraspModelData::FromFile(ReadRuntimeFile((dir / "vr.hprt").string()));
  ASSERT_EQ(data.num_channels(), 27);
  const int classes = static_cast<int>(data.class_names.size());
  // The recordings' rows in order, limited for time; a reset (-1) before every trial.
  const std::int64_t rows = std::min<std::int64_t>(all.size(), 4000);
  int trials = 0;
  {
    std::ofstream out(dir / "samples.bin", std::ios::binary);
    for (std::int64_t i = 0; i < rows; ++i) {
      if (i == 0 || all.trial[std::size_t(i)] != all.trial[std::size_t(i - 1)]) {
        Put<std::int32_t>(out, -1);
        ++trials;
      }
      Put<std::int32_t>(out, 27);
      for (int d = 0; d < 24; ++d) Put<float>(out, all.vr_hand(i, d));
      for (int d = 0; d < 3; ++d) Put<float>(out, all.vr_gaze(i, d));
    }
  }
  EXPECT_GE(trials, 2);
  for (const char* mode : {"windowed", "streaming"}) {
    const auto r = RunClient({"predict", (dir / "vr.hprt").string(), mode, (dir / "samples.bin").string(), (dir / "out.bin").string()});
    ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
    EXPECT_NE(r.out.find("vr_layout hand gaze 27"), std::string::npos) << r.out;
    StreamingPredictor cxx(std::make_shared<const GraspModel>(data),
                           std::string(mode) == "windowed" ? PredictionMode::kWindowed : PredictionMode::kStreaming);
    Reader in(dir / "out.bin");
    int mismatches = 0, ok = 0;
    std::vector<int> best_count(static_cast<std::size_t>(classes), 0);
    std::vector<float> sample(27), like(static_cast<std::size_t>(classes));
    std::vector<double> pose(3);
    for (std::int64_t i = 0; i < rows; ++i) {
      if (i == 0 || all.trial[std::size_t(i)] != all.trial[std::size_t(i - 1)]) cxx.Reset();
      for (int d = 0; d < 24; ++d) sample[std::size_t(d)] = all.vr_hand(i, d);
      for (int d = 0; d < 3; ++d) sample[std::size_t(24 + d)] = all.vr_gaze(i, d);
      const Status st = cxx.Update(sample.data(), 27, like.data());
      ASSERT_EQ(st, Status::kOk) << "row " << i << ": " << cxx.last_error();
      ASSERT_EQ(cxx.GraspPose(pose.data()), Status::kOk);
      ASSERT_EQ(in.Get<std::int32_t>(), 0) << mode << " row " << i;
      for (int c = 0; c < classes; ++c) {
        const float v = in.Get<float>();
        if (std::memcmp(&v, &like[std::size_t(c)], sizeof(float)) != 0) ++mismatches;
      }
      const int best = in.Get<std::int32_t>();
      EXPECT_EQ(best, int(std::max_element(like.begin(), like.end()) - like.begin()));
      ++best_count[std::size_t(std::clamp(best, 0, classes - 1))];
      for (int d = 0; d < 3; ++d) {
        const double v = in.Get<double>();
        if (std::memcmp(&v, &pose[std::size_t(d)], sizeof(double)) != 0) ++mismatches;
      }
      ++ok;
    }
    EXPECT_TRUE(in.AtEnd());
    EXPECT_EQ(ok, rows);
    EXPECT_EQ(mismatches, 0) << mode;
    std::cout << "[ csharp ] " << mode << ": " << rows << " VR rows, " << trials << " trials, " << classes << " classes\n";
  }
}

// The C ABI's own status and message for a call made here with the same arguments.
struct Expected {
  std::string type;
  int status;
  std::string message;
};

Expected FromC(hp_status s) {
  const std::map<int, std::string> types = {{HP_ERR_ARGUMENT, "HandposeArgumentException"},
                                            {HP_ERR_INPUT, "HandposeInputException"},
                                            {HP_ERR_KIND, "HandposeModelKindException"},
                                            {HP_ERR_IO, "HandposeModelFileException"},
                                            {HP_ERR_FORMAT, "HandposeModelFileException"},
                                            {HP_ERR_TRUNCATED, "HandposeModelFileException"},
                                            {HP_ERR_CHECKSUM, "HandposeModelFileException"}};
  if (s >= 0) return {"none", 0, ""};
  return {types.count(s) ? types.at(s) : "HandposeException", static_cast<int>(s), hp_last_error()};
}

TEST(CSharpClient, BadInputGivesTheRuntimesErrorAsAManagedException) {
  HANDPOSE_REQUIRE_MONO();
  testing::TempDir dir;
  // The exported estimation model and a VR grasp model with templates, as files.
  const auto grasp = VrModel();
  WriteRuntimeFile((dir / "vr.hprt").string(), grasp.ToFile());
  GraspModelData plain = VrModel();
  plain.template_dof_names.clear();
  plain.template_wraps.clear();
  plain.templates.resize(0, 0);
  WriteRuntimeFile((dir / "plain.hprt").string(), plain.ToFile());
  const Exported& e = GetExported();
  if (!e.skip.empty()) GTEST_SKIP() << e.skip;
  const fs::path est = e.model;
  std::vector<unsigned char> bytes;
  {
    std::ifstream in(est, std::ios::binary);
    bytes.assign(std::istreambuf_iterator<char>(in), {});
  }
  ASSERT_GT(bytes.size(), 1000u);
  {
    std::ofstream(dir / "truncated.hprt", std::ios::binary).write(reinterpret_cast<const char*>(bytes.data()), 700);
    auto bad = bytes;
    bad[bad.size() / 2] ^= 0x10;
    std::ofstream(dir / "corrupted.hprt", std::ios::binary).write(reinterpret_cast<const char*>(bad.data()), std::streamsize(bad.size()));
    testing::WriteText(dir / "text.hprt", "handpose model, honestly\n");
  }
  const auto r = RunClient({"errors", est.string(), (dir / "vr.hprt").string(), dir.path().string()});
  ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
  std::map<std::string, std::vector<std::string>> got;
  std::istringstream lines(r.out);
  std::string line;
  while (std::getline(lines, line)) {
    std::vector<std::string> fields;
    std::stringstream ss(line);
    std::string f;
    while (std::getline(ss, f, '\t')) fields.push_back(f);
    if (!fields.empty()) got[fields[0]] = fields;
  }

  // The same calls through the C ABI here give the expected exception type, status and message.
  hp_model* m = nullptr;
  hp_model* g = nullptr;
  ASSERT_EQ(hp_model_load(est.c_str(), &m), HP_OK);
  ASSERT_EQ(hp_model_load((dir / "vr.hprt").c_str(), &g), HP_OK);
  std::map<std::string, Expected> want;
  hp_model* tmp = nullptr;
  want["load_missing"] = FromC(hp_model_load((dir / "missing.hprt").c_str(), &tmp));
  want["load_null_path"] = FromC(hp_model_load(nullptr, &tmp));
  want["load_null_bytes"] = FromC(hp_model_load_memory(nullptr, 0, &tmp));
  const unsigned char one_byte = 0;
  want["load_empty_bytes"] = FromC(hp_model_load_memory(&one_byte, 0, &tmp));
  want["load_truncated"] = FromC(hp_model_load((dir / "truncated.hprt").c_str(), &tmp));
  want["load_corrupted"] = FromC(hp_model_load((dir / "corrupted.hprt").c_str(), &tmp));
  {
    auto bad = bytes;
    bad[bad.size() / 2] ^= 0x10;
    want["load_corrupted_memory"] = FromC(hp_model_load_memory(bad.data(), bad.size(), &tmp));
  }
  want["load_not_a_model"] = FromC(hp_model_load((dir / "text.hprt").c_str(), &tmp));
  hp_estimator* est_tmp = nullptr;
  hp_predictor* pred_tmp = nullptr;
  want["estimator_from_grasp_model"] = FromC(hp_estimator_create(g, &est_tmp));
  want["predictor_from_estimation_model"] = FromC(hp_predictor_create(m, HP_PREDICT_WINDOWED, &pred_tmp));
  want["predictor_bad_mode"] = FromC(hp_predictor_create(g, 7, &pred_tmp));
  hp_estimator* es = nullptr;
  ASSERT_EQ(hp_estimator_create(m, &es), HP_OK);
  std::vector<double> pose(48);
  const hp_contact two[2] = {{1, 1.0, 2.0}, {2, 2.0, 2.5}};
  want["update_null_pose"] = FromC(hp_estimator_update(es, two, 2, nullptr, 0, nullptr));
  want["update_null_contacts"] = FromC(hp_estimator_update(es, nullptr, 3, pose.data(), 48, nullptr));
  want["update_count_past_array"] = {"HandposeArgumentException", HP_ERR_ARGUMENT,
                                     "Estimator.Update: count 3 outside the contact array's 0..2"};
  want["update_short_pose"] = FromC(hp_estimator_update(es, two, 2, pose.data(), 3, nullptr));
  hp_contact six[6];
  for (int c = 0; c < 6; ++c) six[c] = {10 + c, 1.0 + c, 2.0};
  want["update_six_contacts"] = FromC(hp_estimator_update(es, six, 6, pose.data(), 48, nullptr));
  // C#'s double.NaN has the sign bit set (the runtime prints it as -nan).
  const hp_contact nan[2] = {{1, std::copysign(std::nan(""), -1.0), 2.0}, {2, 2.0, 2.5}};
  want["update_nan"] = FromC(hp_estimator_update(es, nan, 2, pose.data(), 48, nullptr));
  const hp_contact dup[2] = {{4, 1.0, 2.0}, {4, 2.0, 2.5}};
  want["update_duplicate_ids"] = FromC(hp_estimator_update(es, dup, 2, pose.data(), 48, nullptr));
  want["set_units_undefined"] = FromC(hp_estimator_set_units(es, 9));
  want["update_after_errors"] = {"none", 0, ""};
  want["update_empty_frame"] = {"none", 0, ""};
  hp_predictor* p = nullptr;
  ASSERT_EQ(hp_predictor_create(g, HP_PREDICT_STREAMING, &p), HP_OK);
  std::vector<float> like(3), sample(27, 0.0f), longer(28, 0.0f), nan_sample(27, 0.0f);
  nan_sample[1] = std::nanf("");
  double gpose[3];
  want["grasp_pose_before_update"] = FromC(hp_predictor_grasp_pose(p, gpose, 3));
  want["predict_null_sample"] = FromC(hp_predictor_update(p, nullptr, 0, like.data(), 3));
  want["predict_null_likelihoods"] = FromC(hp_predictor_update(p, sample.data(), 27, nullptr, 0));
  want["predict_wrong_channels"] = FromC(hp_predictor_update(p, longer.data(), 28, like.data(), 3));
  want["predict_nan"] = FromC(hp_predictor_update(p, nan_sample.data(), 27, like.data(), 3));
  want["predict_short_likelihoods"] = FromC(hp_predictor_update(p, sample.data(), 27, like.data(), 1));
  double gt[3];
  want["template_negative_class"] = FromC(hp_model_grasp_template(g, -1, gt, 3));
  want["template_class_past_end"] = FromC(hp_model_grasp_template(g, 3, gt, 3));
  want["template_short_buffer"] = FromC(hp_model_grasp_template(g, 0, gt, 2));
  want["template_empty_buffer"] = FromC(hp_model_grasp_template(g, 0, nullptr, 0));
  want["template_estimation_model"] = FromC(hp_model_grasp_template(m, 0, pose.data(), 48));
  {
    hp_model* no_templates = nullptr;
    ASSERT_EQ(hp_model_load((dir / "plain.hprt").c_str(), &no_templates), HP_OK) << hp_last_error();
    ASSERT_EQ(hp_model_num_dofs(no_templates), 0);
    want["template_no_templates"] = FromC(hp_model_grasp_template(no_templates, 0, nullptr, 0));
    hp_model_free(no_templates);
  }
  want["template_after_dispose"] = {"ObjectDisposedException", 0, "Handpose.Runtime.Model"};
  want["estimator_after_dispose"] = {"ObjectDisposedException", 0, "Handpose.Runtime.Estimator"};
  want["estimator_reset_after_dispose"] = {"ObjectDisposedException", 0, "Handpose.Runtime.Estimator"};
  want["predictor_after_dispose"] = {"ObjectDisposedException", 0, "Handpose.Runtime.Predictor"};
  want["estimator_outlives_model"] = {"none", 0, ""};
  // Its object name is the binding's or, when Dispose lands between the binding's check and
  // the call, the marshaller's (SafeHandle): only the type is fixed.
  want["dispose_while_streaming"] = {"ObjectDisposedException", 0, "*"};
  want["after_finalizers"] = {"none", 0, ""};
  want["model_after_dispose"] = {"ObjectDisposedException", 0, "Handpose.Runtime.Model"};
  hp_predictor_free(p);
  hp_estimator_free(es);
  hp_model_free(m);
  hp_model_free(g);

  for (const auto& [name, w] : want) {
    ASSERT_TRUE(got.count(name)) << "case " << name << " missing from the client's output:\n" << r.out << r.err;
    const auto& f = got[name];
    ASSERT_GE(f.size(), 3u) << name;
    EXPECT_EQ(f[1], w.type) << name;
    EXPECT_EQ(std::stoi(f[2]), w.status) << name;
    if (w.message != "*") {
      EXPECT_EQ(f.size() > 3 ? f[3] : std::string(), w.message) << name;
    }
    if (w.status < 0) {
      EXPECT_FALSE(w.message.empty()) << name << ": the runtime gave no message";
    }
  }
  EXPECT_EQ(got.size(), want.size() + 2) << r.out;  // + the layout and call-count lines
  ASSERT_TRUE(got.count("dispose_while_streaming_calls"));
  EXPECT_EQ(got["dispose_while_streaming_calls"][1], "some");
  ASSERT_TRUE(got.count("layout"));
  EXPECT_EQ(got["layout"][1], std::to_string(sizeof(hp_contact)));
  EXPECT_EQ(got["layout"][2], std::to_string(sizeof(hp_frame_info)));
  // Statuses of every family were exercised.
  for (const char* c : {"load_missing", "load_truncated", "load_corrupted", "load_not_a_model"})
    EXPECT_NE(want[c].status, 0) << c;
  EXPECT_EQ(want["load_truncated"].status, HP_ERR_TRUNCATED);
  EXPECT_NE(want["load_empty_bytes"].status, HP_ERR_ARGUMENT);
  EXPECT_EQ(want["load_corrupted"].status, HP_ERR_CHECKSUM);
  EXPECT_EQ(want["update_six_contacts"].status, HP_ERR_INPUT);
  for (const char* c : {"template_negative_class", "template_class_past_end", "template_short_buffer",
                        "template_empty_buffer", "template_estimation_model", "template_no_templates"})
    EXPECT_EQ(want[c].status, HP_ERR_ARGUMENT) << c;
  EXPECT_NE(want["template_no_templates"].message.find("no grasp pose templates"), std::string::npos);
  EXPECT_NE(want["template_empty_buffer"].message.find("null pose buffer"), std::string::npos);
}

// Model.GraspTemplate (both overloads) gives each class's stored template bit for bit: the
// values the test put into the model, not a recomputation through the same C ABI.
TEST(CSharpClient, GraspTemplatesAreTheStoredPoses) {
  HANDPOSE_REQUIRE_MONO();
  testing::TempDir dir;
  GraspModelData data = VrModel();
  const double written[3][3] = {{2.9, -1.0 / 3.0, 0.0625}, {-3.05, 1.2345678901234567, 7e-9}, {0.5, -0.75, 1.0 / 11.0}};
  for (int c = 0; c < 3; ++c)
    for (int d = 0; d < 3; ++d) data.templates(d, c) = written[c][d];
  WriteRuntimeFile((dir / "vr.hprt").string(), data.ToFile());
  const auto r = RunClient({"templates", (dir / "vr.hprt").string(), (dir / "out.bin").string()});
  ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
  Reader in(dir / "out.bin");
  ASSERT_EQ(in.Get<std::int32_t>(), 3);
  ASSERT_EQ(in.Get<std::int32_t>(), 3);
  int mismatches = 0;
  for (int c = 0; c < 3; ++c)
    for (int overload = 0; overload < 2; ++overload)
      for (int d = 0; d < 3; ++d) {
        const double v = in.Get<double>();
        if (std::memcmp(&v, &written[c][d], sizeof(double)) != 0) {
          ++mismatches;
          ADD_FAILURE() << "class " << c << " dof " << d << (overload ? " (allocating)" : " (span)") << ": " << v
                        << " != " << written[c][d];
        }
      }
  EXPECT_TRUE(in.AtEnd());
  EXPECT_EQ(mismatches, 0);
}

TEST(CSharpClient, PerFramePathAllocatesNothing) {
  HANDPOSE_REQUIRE_MONO();
  const Exported& e = GetExported();
  if (!e.skip.empty()) GTEST_SKIP() << e.skip;
  testing::TempDir dir;
  WriteRuntimeFile((dir / "vr.hprt").string(), VrModel().ToFile());
  {
    // New contact ids every 7th frame, so relabelling is on the measured path too.
    std::ofstream out(dir / "frames.bin", std::ios::binary);
    for (std::size_t i = 0; i < e.frames.size(); ++i) {
      Put<std::int32_t>(out, static_cast<std::int32_t>(e.frames[i].size()));
      for (const auto& c : e.frames[i]) {
        Put<std::int64_t>(out, i % 7 == 0 ? c.id + 1000000 : c.id);
        Put<double>(out, c.x);
        Put<double>(out, c.y);
      }
    }
  }
  const auto r = RunClient({"alloc", e.model.string(), (dir / "frames.bin").string(), (dir / "vr.hprt").string()});
  ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
  std::map<std::string, long long> v;
  std::istringstream in(r.out);
  std::string key;
  long long value;
  while (in >> key >> value) v[key] = value;
  std::cout << r.out;
  ASSERT_EQ(v.count("estimator_bytes"), 1u) << r.out;
  EXPECT_EQ(v["frames"], 10000);
  EXPECT_GT(v["relabels"], 1000);
  EXPECT_EQ(v["estimator_bytes"], 0);
  EXPECT_EQ(v["predictor_bytes"], 0);
  EXPECT_EQ(v["rig_bytes"], 0);
  // The counter sees allocations: 10,000 double[48] are at least 3.84 MB.
  EXPECT_GE(v["control_bytes"], 10000LL * 48 * 8);
}

TEST(CSharpClient, BindingDeclaresEveryHeaderFunction) {
  HANDPOSE_REQUIRE_MONO();
  auto r = RunClient({"header", HANDPOSE_RUNTIME_HEADER});
  EXPECT_EQ(r.exit_code, 0) << r.out << r.err;
  EXPECT_NE(r.out.find("problems 0"), std::string::npos) << r.out;
  // A header that gained a function (and changed another's parameters) fails the check.
  testing::TempDir dir;
  std::string header = testing::ReadText(HANDPOSE_RUNTIME_HEADER);
  const std::string anchor = "HP_API hp_status hp_estimator_reset(hp_estimator* estimator);";
  ASSERT_NE(header.find(anchor), std::string::npos);
  header.replace(header.find(anchor), anchor.size(),
                 "HP_API hp_status hp_estimator_reset(hp_estimator* estimator, int keep_labels);\n"
                 "HP_API int hp_estimator_num_relabels(const hp_estimator* estimator);");
  testing::WriteText(dir / "handpose_runtime.h", header);
  r = RunClient({"header", (dir / "handpose_runtime.h").string()});
  EXPECT_EQ(r.exit_code, 1) << r.out << r.err;
  EXPECT_NE(r.out.find("missing in the binding: hp_estimator_num_relabels"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("hp_estimator_reset: header has 2 parameters, binding 1"), std::string::npos) << r.out;
}

TEST(CSharpClient, HandRigMatchesRotationMatrices) {
  HANDPOSE_REQUIRE_MONO();
  const auto r = RunClient({"rig"});
  EXPECT_EQ(r.exit_code, 0) << r.out << r.err;
  EXPECT_NE(r.out.find("flexion_to_palm ok"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("above_screen_is_up ok"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("expected a mirroring map"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("layout True True"), std::string::npos) << r.out;
}

}  // namespace HANDPOSE_TEST_FILE_ID
}  // namespace
}  // namespace handpose::runtime
