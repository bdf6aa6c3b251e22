// Tag detection plus PnP solve on generated board images. Run: build/tests/bench/calibration_bench

#include <benchmark/benchmark.h>

#include "simulation/scene.h"
#include "perception/cell_calibration.h"

namespace {

using namespace stablegrasp;

void BM_DetectAndSolve(benchmark::State& state, const std::string& camera) {
  const std::vector<geometry::PreparedModel> models = simulation::PrepareCatalogue("closures");
  std::vector<std::pair<datasets::Scene, core::GrayImage>> shots;
  for (uint64_t seed = 1; seed <= 8; ++seed) {
    simulation::SceneParams p;
    p.camera = camera;
    core::Rng rng(seed);
    datasets::Scene s = simulation::ComposeScene(models, p, rng);
    simulation::DepthNoiseParams none;
    none.enabled = false;
    core::GrayImage g = simulation::RenderScene(s, models, none, rng).gray;
    shots.emplace_back(std::move(s), std::move(g));
  }
  const perception::TagDetector detector;  // built once, as the CLI does
  size_t i = 0;
  for (auto _ : state) {
    const auto& [scene, gray] = shots[i++ % shots.size()];
    benchmark::DoNotOptimize(
        perception::CalibrateCell(detector.Detect(gray), scene.board, scene.camera).X_CK);
  }
}
BENCHMARK_CAPTURE(BM_DetectAndSolve, 640x480, std::string("640x480"))
    ->Unit(benchmark::kMillisecond)
    ->Repetitions(3)
    ->ReportAggregatesOnly(true);
BENCHMARK_CAPTURE(BM_DetectAndSolve, 1280x720, std::string("1280x720"))
    ->Unit(benchmark::kMillisecond)
    ->Repetitions(3)
    ->ReportAggregatesOnly(true);

}  // namespace

BENCHMARK_MAIN();
