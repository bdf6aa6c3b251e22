// Scan to identified, verified poses on generated 640x480 scans with Kinect noise, per stage and
// per object: segmentation (depth to cloud, belt, clusters, normals) and registration (touching
// clusters split and registered part by part), itself split into the global search (resting-pose
// grid and local search), ICP, verification (renders and the image refinement) and the FPFH
// fallback.
// Run: build/tests/bench/localize_bench. Counters are milliseconds per object on one thread.

#include <benchmark/benchmark.h>

#include "tests/bench/bench_main.h"

#include <chrono>

#include "simulation/scene.h"
#include "perception/segmentation.h"
#include "registration/prior_registration.h"
#include "tests/catalogue.h"

namespace {

using namespace stablegrasp;
using Clock = std::chrono::steady_clock;

struct Shot {
  datasets::Scene scene;
  datasets::SceneFrame frame;
};

const std::vector<geometry::PreparedModel>& Models() { return testing::Catalogue(); }

const registration::ModelLibrary& Library() {
  static const registration::ModelLibrary library(Models());
  return library;
}

std::vector<Shot> MakeShots(double clutter, uint64_t first_seed) {
  std::vector<Shot> out;
  for (uint64_t seed = first_seed; seed < first_seed + 10; ++seed) {
    simulation::SceneParams p;
    p.clutter = clutter;
    core::Rng rng(seed);
    datasets::Scene s = simulation::ComposeScene(Models(), p, rng);
    datasets::SceneFrame f = simulation::RenderScene(s, Models(), simulation::DepthNoiseParams{}, rng);
    out.push_back({std::move(s), std::move(f)});
  }
  return out;
}

double Ms(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double, std::milli>(b - a).count();
}

void Localize(benchmark::State& state, double clutter) {
  const std::vector<Shot> shots = MakeShots(clutter, clutter > 0 ? 200 : 100);
  Library();  // built outside the timing
  double segment_ms = 0, register_ms = 0;
  registration::RegistrationTimes stages;
  int64_t objects = 0;
  for (auto _ : state) {
    for (const Shot& s : shots) {
      const auto t0 = Clock::now();
      const auto seg = perception::SegmentScene(s.frame.depth, s.scene.camera, s.scene.X_CK,
                                                perception::ForBelt(s.scene.belt));
      const auto t1 = Clock::now();
      const registration::Observation obs{&s.frame.depth, s.scene.camera, s.scene.X_CK};
      for (const auto& cluster : seg.clusters)
        for (const auto& r : registration::RegisterTouching(cluster, Library(), obs))
          stages += r.times;
      const auto t2 = Clock::now();
      segment_ms += Ms(t0, t1), register_ms += Ms(t1, t2);
      objects += static_cast<int64_t>(s.scene.objects.size());
    }
  }
  const double n = static_cast<double>(std::max<int64_t>(objects, 1));
  state.counters["segment_ms_per_object"] = segment_ms / n;
  state.counters["register_ms_per_object"] = register_ms / n;
  state.counters["total_ms_per_object"] = (segment_ms + register_ms) / n;
  state.counters["search_ms_per_object"] = stages.search / n;
  state.counters["icp_ms_per_object"] = stages.icp / n;
  state.counters["verify_ms_per_object"] = stages.verify / n;
  state.counters["features_ms_per_object"] = stages.features / n;
  state.counters["objects_per_scene"] = n / static_cast<double>(state.iterations() * shots.size());
}

void BM_LocalizeSeparated(benchmark::State& state) { Localize(state, 0.0); }
void BM_LocalizeTouching(benchmark::State& state) { Localize(state, 1.0); }
BENCHMARK(BM_LocalizeSeparated)->Unit(benchmark::kMillisecond)->Iterations(2);
BENCHMARK(BM_LocalizeTouching)->Unit(benchmark::kMillisecond)->Iterations(1);

}  // namespace

STABLEGRASP_BENCHMARK_MAIN();
