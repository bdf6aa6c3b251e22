// Segmentation (plane, surfaces, clusters; no normals) on generated 640x480 scans with Kinect
// noise, and on the 45 real Kinect scans of ../shared/real/osd-learn in the plane's own frame.
// Run: build/tests/bench/segmentation_bench. Also reports how often every visible product (>= 60
// pixels) became exactly one cluster, for separated products (default 4 mm gaps).

#include <benchmark/benchmark.h>

#include "tests/bench/bench_main.h"

#include <cstdio>
#include <map>

#include <filesystem>

#include "datasets/bop.h"
#include "datasets/scene.h"
#include "pipeline/cell_frame.h"
#include "perception/segmentation.h"

namespace {

using namespace stablegrasp;

struct Shot {
  datasets::Scene scene;
  datasets::SceneFrame frame;
};

const std::vector<Shot>& Shots() {
  static const std::vector<Shot> shots = [] {
    const auto models = datasets::PrepareCatalogue("all");
    std::vector<Shot> out;
    for (uint64_t seed = 1; seed <= 40; ++seed) {
      datasets::SceneParams p;
      core::Rng rng(seed);
      datasets::Scene s = datasets::ComposeScene(models, p, rng);
      datasets::SceneFrame f = datasets::RenderScene(s, models, datasets::DepthNoiseParams{}, rng);
      out.push_back({std::move(s), std::move(f)});
    }
    return out;
  }();
  return shots;
}

void BM_Segment(benchmark::State& state) {
  Shots();  // generate outside the timing
  size_t i = 0;
  int64_t objects = 0;
  for (auto _ : state) {
    const Shot& s = Shots()[i++ % Shots().size()];
    const auto seg = perception::SegmentScene(s.frame.depth, s.scene.camera, s.scene.X_CK,
                                              perception::ForBelt(s.scene.belt));
    objects += static_cast<int64_t>(seg.clusters.size());
  }
  state.counters["clusters_per_scene"] =
      static_cast<double>(objects) / static_cast<double>(state.iterations());
  // Quality over the whole set, outside the timing.
  int exact = 0;
  for (const Shot& s : Shots()) {
    const auto seg = perception::SegmentScene(s.frame.depth, s.scene.camera, s.scene.X_CK,
                                              perception::ForBelt(s.scene.belt));
    std::map<int, int> visible;
    for (int l : s.frame.labels.data)
      if (l >= 0) ++visible[l];
    int expected = 0;
    for (const auto& [label, count] : visible) expected += count >= 60 ? 1 : 0;
    exact += static_cast<int>(seg.clusters.size()) == expected ? 1 : 0;
    if (static_cast<int>(seg.clusters.size()) != expected) {
      std::fprintf(stderr, "mismatch: %zu clusters for %d visible products (", seg.clusters.size(),
                   expected);
      for (const auto& [label, count] : visible) std::fprintf(stderr, " %d", count);
      std::fprintf(stderr, " px; clusters");
      for (const auto& c : seg.clusters) std::fprintf(stderr, " %d", c.size());
      std::fprintf(stderr, ")\n");
    }
  }
  state.counters["scenes_exact_share"] =
      static_cast<double>(exact) / static_cast<double>(Shots().size());
}
BENCHMARK(BM_Segment)->Unit(benchmark::kMillisecond);

// The real scans (read once, outside the timing), each in its plane frame: the segmentation of
// `stablegrasp segment` (the frame's own plane fit is timed apart).
struct RealShot {
  datasets::SceneView view;
  core::Pose X_CK;
};
const std::vector<RealShot>& RealShots() {
  static const std::vector<RealShot> shots = [] {
    std::vector<RealShot> out;
    const std::filesystem::path dir =
        std::filesystem::path(STABLEGRASP_SOURCE_DIR) / ".." / "shared" / "real" / "osd-learn";
    if (!std::filesystem::exists(dir / "test")) return out;
    for (const auto& image : datasets::ListBopImages(dir.string()).images) {
      RealShot s{datasets::ReadBopScene(image.scene_dir, image.im_id), {}};
      s.X_CK = pipeline::PlaneCellFrame(s.view).X_CK;
      out.push_back(std::move(s));
    }
    return out;
  }();
  return shots;
}
/// Runs `stage` on the real scans in turn.
template <typename Stage>
void OverRealShots(benchmark::State& state, Stage&& stage) {
  if (RealShots().empty()) {
    state.SkipWithError("../shared/real/osd-learn is not beside the project");
    return;
  }
  size_t i = 0;
  for (auto _ : state) benchmark::DoNotOptimize(stage(RealShots()[i++ % RealShots().size()]));
}
void BM_SegmentOsd(benchmark::State& state) {
  OverRealShots(state, [](const RealShot& s) {
    return perception::SegmentScene(s.view.depth, s.view.camera, s.X_CK);
  });
}
BENCHMARK(BM_SegmentOsd)->Unit(benchmark::kMillisecond);
void BM_PlaneFrameOsd(benchmark::State& state) {
  OverRealShots(state, [](const RealShot& s) {
    return perception::EstimatePlaneFrame(s.view.depth, s.view.camera);
  });
}
BENCHMARK(BM_PlaneFrameOsd)->Unit(benchmark::kMillisecond);

}  // namespace

STABLEGRASP_BENCHMARK_MAIN();
