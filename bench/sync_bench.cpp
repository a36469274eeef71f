// Benchmarks of handpose-sync: the whole synchronisation of a simulated 10-minute
// session (120 Hz model outputs, 60 Hz TUIO log; reading, offset/drift search, tablet
// fit, labels, interpolation; no marker fit), the mismatch curve alone, and the Ceres
// marker fit per frame. The session generator is the tests' (tests/sync/sim_session.hpp).
#include <benchmark/benchmark.h>

#include <cstdlib>

#include "handpose/mocap/mocap.hpp"
#include "handpose/sync/session_sync.hpp"
#include "sim_session.hpp"

namespace {

using namespace handpose;

const std::filesystem::path& TenMinuteSession() {
  static handpose::testing::TempDir dir;
  static bool made = false;
  if (!made) {
    setenv("HANDPOSE_SOURCE_DIR", HANDPOSE_SOURCE_DIR, 0);
    sync::test::SimOptions o;
    o.seed = 5;
    o.mocap_s = 600.0;
    o.markers = false;
    o.offset_s = -7.5;
    o.drift_ppm = 30.0;
    sync::test::SimulateSession(o, dir.path());
    made = true;
  }
  return dir.path();
}

void BM_SyncTenMinuteSession(benchmark::State& state) {
  const auto& dir = TenMinuteSession();
  const sync::SessionDescriptor d = sync::ReadSessionDescriptor(dir);
  double err_ms = 0;
  for (auto _ : state) {
    const sync::SyncResult r = sync::SynchronizeSession(d, sync::SyncOptions{});
    err_ms = (r.clock.offset_s + 7.5) * 1000;
    benchmark::DoNotOptimize(r.time_s.data());
  }
  state.counters["offset_err_ms"] = err_ms;
}
BENCHMARK(BM_SyncTenMinuteSession)->Unit(benchmark::kMillisecond)->Iterations(3);

void BM_MismatchCurve60s(benchmark::State& state) {
  // 10 minutes of contacts; a +-30 s window at 1 ms: 60001 offsets.
  Rng rng(2);
  std::vector<double> mt, tt;
  std::vector<int> mc, tc;
  std::vector<std::pair<double, double>> c;
  for (double t = 1; t < 600;) {
    const double len = rng.Uniform(0.2, 1.5);
    c.emplace_back(t, t + len);
    t += len + rng.Uniform(0.2, 1.5);
  }
  auto count = [&](double x) {
    auto it = std::upper_bound(c.begin(), c.end(), std::make_pair(x, 1e300));
    return it != c.begin() && x < std::prev(it)->second ? 1 : 0;
  };
  for (int i = 0; i < 120 * 600; ++i) mt.push_back(i / 120.0), mc.push_back(count(i / 120.0));
  for (int k = 0; k < 60 * 590; ++k) tt.push_back(k / 60.0), tc.push_back(count(3.0 + k / 60.0));
  const auto a = sync::MakeCountSignal(mt, mc), b = sync::MakeCountSignal(tt, tc);
  for (auto _ : state) benchmark::DoNotOptimize(sync::ComputeMismatchCurve(a, b, -30000, 30000).mismatch_ms.data());
}
BENCHMARK(BM_MismatchCurve60s)->Unit(benchmark::kMillisecond);

void BM_MarkerFitPerFrame(benchmark::State& state) {
  static handpose::testing::TempDir dir;
  static io::MocapRecording rec;
  if (rec.num_frames() == 0) {
    sync::test::SimOptions o;
    o.seed = 6;
    o.mocap_s = 10.0;
    o.model_outputs = false;
    sync::test::SimulateSession(o, dir.path());
    rec = io::ReadMocap(dir / "mocap.c3d");
  }
  const auto& model = sync::test::Model();
  const sync::MarkerMap map = sync::MarkerMapFromModel(model, rec.marker_labels, {});
  sync::MarkerFitOptions fo;
  fo.calibrate = false;
  const int frames = 120;
  for (auto _ : state) benchmark::DoNotOptimize(sync::FitMarkers(model, rec, map, fo, 0, frames).fitted_frames);
  state.SetItemsProcessed(state.iterations() * frames);
}
BENCHMARK(BM_MarkerFitPerFrame)->Unit(benchmark::kMillisecond)->Iterations(2);

}  // namespace

BENCHMARK_MAIN();
