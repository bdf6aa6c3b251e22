// The main job, scan to grasps, on generated 640x480 scans with 4 products each (Kinect noise):
// calibration from the tag image, segmentation, registration, Embree accessibility, planning,
// verification; figures off. Counters are mean milliseconds per scene per stage, one thread.
// Also: accessibility of 5,000 nodes of one product among neighbours on the belt, on one thread
// (/1, the default) and on one per core (/0; wall time).
// Run: build/tests/bench/run_bench

#include <benchmark/benchmark.h>

#include "tests/bench/bench_main.h"

#include <filesystem>
#include <nlohmann/json.hpp>

#include "geometry/primitives.h"
#include "datasets/json_io.h"
#include "simulation/products.h"
#include "simulation/scene.h"
#include "geometry/surface_nodes.h"
#include "grasp/accessibility.h"
#include "pipeline/generate.h"
#include "pipeline/run.h"

namespace {

using namespace stablegrasp;
namespace fs = std::filesystem;

const std::string& Dataset() {
  static const std::string dir = [] {
    const fs::path root = fs::temp_directory_path() / "stablegrasp_run_bench";
    fs::remove_all(root);
    pipeline::GenerateParams g;
    g.out_dir = (root / "dataset").string();
    g.scenes = 10;
    g.seed = 5;
    g.scene.min_objects = g.scene.max_objects = 4;
    pipeline::GenerateDataset(g);
    return g.out_dir;
  }();
  return dir;
}

void BM_ScanToGrasps(benchmark::State& state) {
  pipeline::RunParams p;
  p.dataset_dir = Dataset();
  p.out_dir = (fs::path(Dataset()).parent_path() / "results").string();
  p.figures = false;
  nlohmann::json stages;
  int grasped = 0, objects = 0;
  for (auto _ : state) {
    const pipeline::RunSummary s = pipeline::RunPipeline(p);
    grasped = s.grasped, objects = s.objects;
    stages = datasets::ReadJsonFile(p.out_dir + "/summary.json")["mean_stage_ms_per_scene"];
  }
  for (auto& [stage, ms] : stages.items()) state.counters[stage + "_ms"] = ms.get<double>();
  state.counters["objects"] = objects;
  state.counters["grasped"] = grasped;
}
BENCHMARK(BM_ScanToGrasps)->Unit(benchmark::kMillisecond)->Iterations(2);

void BM_Accessibility5000Nodes(benchmark::State& state) {
  const auto catalogue = simulation::ProductCatalogue("closures");
  const core::TriangleMesh& mesh = catalogue[2].mesh;  // closure-tall-head-45
  geometry::NodeParams np;
  np.spacing = 0.00105;
  core::SurfaceNodes nodes = geometry::SampleSurfaceNodes(mesh, np);
  geometry::Raycaster scene;
  grasp::AccessScene access{&scene, {}, 0.0};
  for (const auto& m : geometry::BeltMeshes(geometry::Belt{}))
    access.belt_geometries.push_back(scene.Add(m, core::Pose::Identity()));
  const int object = scene.Add(mesh, core::Pose::Identity());
  for (const double x : {-0.05, 0.05}) {  // two neighbours, 5 mm away
    core::Pose X = core::Pose::Identity();
    X.translation().x() = x;
    scene.Add(mesh, X);
  }
  scene.Commit();
  grasp::Accessibility a;
  grasp::FingertipParams tip;
  tip.threads = static_cast<int>(state.range(0));  // 0: one per core
  for (auto _ : state) a = grasp::ComputeAccessibility(access, object, nodes, tip);
  state.counters["nodes"] = static_cast<double>(nodes.positions.cols());
  state.counters["reachable"] = a.reachable();
}
BENCHMARK(BM_Accessibility5000Nodes)->Arg(1)->Arg(0)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace

STABLEGRASP_BENCHMARK_MAIN();
