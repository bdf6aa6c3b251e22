// `stablegrasp demo`: the main job on a built-in dataset (generate, calibrate from tags, run,
// summarise).

#include <filesystem>

#include "core/error.h"
#include "datasets/json_io.h"
#include "pipeline/cli/run_options.h"
#include "pipeline/generate.h"

namespace stablegrasp::cli {
namespace {

struct DemoOptions {
  RunOptions run;
  pipeline::BatchParams batch;
  std::string out = "stablegrasp_demo";
  int scenes = 3;
  DemoOptions() { batch.jobs = 0; }  // one per core
};

/// The demo's dataset, generated afresh under `out` (refused when `out` holds something else).
void GenerateDemoDataset(DemoOptions& o) {
  namespace fs = std::filesystem;
  const fs::path root(o.out), marker = root / ".stablegrasp-demo";
  if (fs::exists(root) && !fs::is_empty(root) && !fs::exists(marker))
    throw core::InputError("'" + o.out + "' exists and is not a demo folder: choose another --out");
  fs::remove_all(root / "dataset");
  fs::remove_all(root / "results");
  fs::create_directories(root);
  datasets::WriteTextFile(marker.string(),
                          "written by stablegrasp demo; removed and rewritten by the next\n");
  pipeline::GenerateParams g;
  g.out_dir = (root / "dataset").string();
  g.scenes = o.scenes;
  g.seed = 7;
  g.scene.min_objects = g.scene.max_objects = 4;
  ProgressBar bar("generate");
  pipeline::GenerateDataset(g, std::ref(bar));
  o.run.params.dataset_dir = g.out_dir;
  o.run.params.out_dir = (root / "results").string();
}

}  // namespace

Command AddDemo(CLI::App& app) {
  auto o = std::make_shared<DemoOptions>();
  auto* demo = app.add_subcommand(
      "demo", "The main job on a built-in dataset: generate, calibrate from tags, run, summarise");
  demo->footer(kExitCodes);
  demo->add_option("--out", o->out, "Output folder (re-used by later demos)")
      ->capture_default_str();
  demo->add_option("--scenes", o->scenes, "Scenes to generate")
      ->check(CLI::Range(1, 100))
      ->capture_default_str();
  AddRunOptions(demo, o->run);
  AddLocalizeOptions(demo, o->run.params.localize);
  return {demo, [o] {
            GenerateDemoDataset(*o);
            return RunAndSummarise(o->run, o->batch);
          }};
}

}  // namespace stablegrasp::cli
