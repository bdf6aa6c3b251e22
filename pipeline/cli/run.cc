// `stablegrasp run`: scan to grasps for every product of every scene of a dataset.

#include "pipeline/cli/run_options.h"

namespace stablegrasp::cli {
namespace {

struct RunCommandOptions {
  RunOptions run;
  BatchOptions batch;
};

int RunRun(RunCommandOptions& o, const Invocation& invocation) {
  const pipeline::RunParams& p = o.run.params;
  const bool one_scene = !p.scene_dir.empty();
  PrepareBatch(o.batch, invocation, !p.dataset_dir.empty() ? p.dataset_dir : p.scene_dir, p.split,
               one_scene);
  return RunAndSummarise(o.run, o.batch.batch);
}

}  // namespace

Command AddRun(CLI::App& app, const Invocation& invocation) {
  auto o = std::make_shared<RunCommandOptions>();
  pipeline::RunParams& p = o->run.params;
  auto* run = app.add_subcommand(
      "run", "Scan to grasps: calibrate, localize, plan and verify every product of every scene");
  run->footer(kExitCodes);
  auto* dataset = run->add_option("--dataset", p.dataset_dir, "BOP-layout dataset");
  run->add_option("--scene", p.scene_dir, "One scene folder")->excludes(dataset);
  run->add_option("--models", p.models_dir,
                  "Models folder [default: DATASET/models, or SCENE/../../models]");
  run->add_option("--out", p.out_dir, "Output folder")->required();
  AddImageOptions(run, p.split, p.localize.targets, p.localize.frame);
  AddLocalizeOptions(run, p.localize);
  AddRunOptions(run, o->run);
  AddBatchOptions(run, o->batch);
  return {run, [o, invocation] { return RunRun(*o, invocation); }};
}

}  // namespace stablegrasp::cli
