// Segmentation (plane, segments, clusters; no normals) on generated 640x480 scans with Kinect
// noise, and on the real Kinect scans of ../shared/real/osd-clutter and osd-learn in the plane's
// own frame, with each segmenter (ours, PCL's LCCP, the crease method) side by side.
// Run: build/tests/bench/segmentation_bench [--benchmark_filter=Real]. Also reports how often
// every visible product (>= 60 pixels) became exactly one cluster, for separated products, and
// the real scans' recall and mean IoU.

#include <benchmark/benchmark.h>

#include "tests/bench/bench_main.h"

#include <cstdio>
#include <map>

#include <filesystem>

#include "datasets/bop.h"
#include "simulation/scene.h"
#include "pipeline/cell_frame.h"
#include "perception/segmentation.h"
#include "evaluation/segmentation.h"
#include "pipeline/segment.h"

namespace {

using namespace stablegrasp;

struct Shot {
  datasets::Scene scene;
  datasets::SceneFrame frame;
};

const std::vector<Shot>& Shots() {
  static const std::vector<Shot> shots = [] {
    const auto models = simulation::PrepareCatalogue("all");
    std::vector<Shot> out;
    for (uint64_t seed = 1; seed <= 40; ++seed) {
      simulation::SceneParams p;
      core::Rng rng(seed);
      datasets::Scene s = simulation::ComposeScene(models, p, rng);
      datasets::SceneFrame f = simulation::RenderScene(s, models, simulation::DepthNoiseParams{}, rng);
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

// The real scans (read once, outside the timing), each in its plane frame, as `stablegrasp
// segment` sees them (the frame's own plane fit is timed apart), with their labelled truth.
struct RealShot {
  datasets::SceneView view;
  core::Pose X_CK;
  core::Image<int32_t> truth;
};
const std::vector<RealShot>& RealShots(const std::string& set) {
  static std::map<std::string, std::vector<RealShot>> sets;
  auto& out = sets[set];
  if (!out.empty()) return out;
  const std::filesystem::path dir =
      std::filesystem::path(STABLEGRASP_SOURCE_DIR) / ".." / "shared" / "real" / set;
  if (!std::filesystem::exists(dir / "test")) return out;
  for (const auto& image : datasets::ListBopImages(dir.string()).images) {
    RealShot s{datasets::ReadBopScene(image.scene_dir, image.im_id), {},
               evaluation::ReadTruthSegments(image.scene_dir, image.im_id)};
    s.X_CK = pipeline::PlaneCellFrame(s.view).X_CK;
    out.push_back(std::move(s));
  }
  return out;
}

const char* const kMethods[] = {"convex", "lccp", "crease"};
const char* const kSets[] = {"osd-clutter", "osd-learn"};

/// One segmenter (range 0: kMethods) on one set of real scans (range 1: kSets), the default
/// parameters and the grey image, in turn; the recall at IoU 0.5 and the mean IoU over the set
/// (scored outside the timing) as counters: the baseline and ours side by side.
void BM_SegmentReal(benchmark::State& state) {
  const std::vector<RealShot>& shots = RealShots(kSets[state.range(1)]);
  if (shots.empty()) {
    state.SkipWithError("../shared/real is not beside the project");
    return;
  }
  perception::SegmentationParams p;
  p.method = kMethods[state.range(0)];
  state.SetLabel(std::string(kMethods[state.range(0)]) + " " + kSets[state.range(1)]);
  size_t i = 0;
  for (auto _ : state) {
    const RealShot& s = shots[i++ % shots.size()];
    benchmark::DoNotOptimize(perception::SegmentScene(s.view.depth, s.view.camera, s.X_CK, p,
                                                      &s.view.gray));
  }
  evaluation::SegmentationScore score;
  for (const RealShot& s : shots)
    score += evaluation::ScoreSegmentation(
        s.truth,
        perception::SegmentScene(s.view.depth, s.view.camera, s.X_CK, p, &s.view.gray)
            .segment_labels);
  state.counters["recall"] = score.recall();
  state.counters["mean_iou"] = score.mean_iou();
  state.counters["weighted_overlap"] = score.weighted_overlap();
}
BENCHMARK(BM_SegmentReal)
    ->ArgsProduct({{0, 1, 2}, {0, 1}})
    ->Unit(benchmark::kMillisecond);

void BM_PlaneFrameOsd(benchmark::State& state) {
  const std::vector<RealShot>& shots = RealShots("osd-learn");
  if (shots.empty()) {
    state.SkipWithError("../shared/real/osd-learn is not beside the project");
    return;
  }
  size_t i = 0;
  for (auto _ : state) {
    const RealShot& s = shots[i++ % shots.size()];
    benchmark::DoNotOptimize(perception::EstimatePlaneFrame(s.view.depth, s.view.camera));
  }
}
BENCHMARK(BM_PlaneFrameOsd)->Unit(benchmark::kMillisecond);

}  // namespace

STABLEGRASP_BENCHMARK_MAIN();
