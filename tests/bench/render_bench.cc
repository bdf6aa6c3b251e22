// Depth rendering and scene generation speed. Run: build/tests/bench/render_bench

#include <benchmark/benchmark.h>

#include "geometry/primitives.h"
#include "geometry/raycaster.h"
#include "simulation/scene.h"
#include "tests/catalogue.h"

namespace {

using namespace stablegrasp;

const std::vector<geometry::PreparedModel>& Models() { return testing::Catalogue(); }

datasets::Scene SixObjectScene(const std::string& camera) {
  simulation::SceneParams p;
  p.min_objects = p.max_objects = 6;
  p.camera = camera;
  core::Rng rng(3);
  return simulation::ComposeScene(Models(), p, rng);
}

// One depth frame (ray casting only, acceleration structure built outside the loop).
void BM_DepthFrame(benchmark::State& state, const std::string& camera) {
  const datasets::Scene s = SixObjectScene(camera);
  geometry::Raycaster caster;
  for (const auto& m : geometry::BeltMeshes(s.belt)) caster.Add(m, core::Pose::Identity());
  for (const auto& o : s.objects)
    caster.Add(Models()[static_cast<size_t>(o.model)].model.mesh, o.X_CO);
  caster.Commit();
  geometry::RenderedView view;  // reused, as a generator would
  for (auto _ : state) {
    geometry::RenderView(caster, s.camera, s.X_CK, view);
    benchmark::DoNotOptimize(view.depth.data.data());
  }
  state.counters["rays_per_s"] =
      benchmark::Counter(static_cast<double>(s.camera.width) * s.camera.height,
                         benchmark::Counter::kIsIterationInvariantRate);
}
BENCHMARK_CAPTURE(BM_DepthFrame, 640x480, std::string("640x480"))->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_DepthFrame, 1280x720, std::string("1280x720"))->Unit(benchmark::kMillisecond);

// A whole scene: composition, depth, sensor noise, grey image, per-object silhouettes (no file
// I/O).
void BM_GenerateScene(benchmark::State& state, const std::string& camera) {
  simulation::SceneParams p;
  p.camera = camera;
  uint64_t seed = 1;
  for (auto _ : state) {
    core::Rng rng(seed++);
    const datasets::Scene s = simulation::ComposeScene(Models(), p, rng);
    benchmark::DoNotOptimize(
        simulation::RenderScene(s, Models(), simulation::DepthNoiseParams{}, rng).depth.data.data());
  }
  state.counters["scenes_per_s"] =
      benchmark::Counter(1.0, benchmark::Counter::kIsIterationInvariantRate);
}
BENCHMARK_CAPTURE(BM_GenerateScene, 640x480, std::string("640x480"))->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_GenerateScene, 1280x720, std::string("1280x720"))
    ->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
