// `stablegrasp localize`: find, identify and pose the products in every image of a dataset.

#include "pipeline/localize.h"

#include <cstdio>

#include "pipeline/cli/dataset_options.h"

namespace stablegrasp::cli {
namespace {

struct LocalizeOptions {
  pipeline::LocalizeParams params;
  bool no_cache = false;
  BatchOptions batch;
};

int RunLocalize(LocalizeOptions& o, const Invocation& invocation) {
  pipeline::LocalizeParams& loc = o.params;
  PrepareBatch(o.batch, invocation, loc.dataset_dir, loc.split, false);
  if (o.no_cache) loc.cache_dir.clear();
  ProgressBar bar("localize");
  o.batch.batch.progress = std::ref(bar);
  const auto r = pipeline::LocalizeDataset(loc, o.batch.batch);
  std::printf(
      "%d images (%d failed), %d clusters, %d identified and posed, %.1f s; wrote "
      "%s/poses_bop19.csv\n",
      r.scenes, r.scenes_failed, r.objects, r.objects_found, r.seconds, loc.out_dir.c_str());
  PrintFailures(r.failures);
  return BatchExit(r.internal_errors, r.scenes_failed == 0);
}

}  // namespace

Command AddLocalize(CLI::App& app, const Invocation& invocation) {
  auto o = std::make_shared<LocalizeOptions>();
  pipeline::LocalizeParams& loc = o->params;
  auto* localize = app.add_subcommand(
      "localize", "Find, identify and pose the products in every image of a dataset");
  localize->footer(kExitCodes);
  localize->add_option("--dataset", loc.dataset_dir, "BOP-layout dataset")->required();
  localize->add_option("--models", loc.models_dir, "Models folder [default: DATASET/models]");
  localize->add_flag("--models-eval", loc.models_eval, "Use DATASET/models_eval (BOP) instead");
  localize->add_option("--calibration", loc.calibration,
                       "calibration.json: a fixed camera's pose in the cell");
  localize->add_option("--out", loc.out_dir, "Output folder")->required();
  AddImageOptions(localize, loc.split, loc.targets, loc.frame);
  AddLocalizeOptions(localize, loc);
  localize->add_option("--cache-dir", loc.cache_dir, "Model-library cache")->capture_default_str();
  localize->add_flag("--no-cache", o->no_cache, "Build the model library without the cache");
  AddBatchOptions(localize, o->batch);
  return {localize, [o, invocation] { return RunLocalize(*o, invocation); }};
}

}  // namespace stablegrasp::cli
