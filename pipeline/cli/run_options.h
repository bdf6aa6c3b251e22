#pragma once
/// @file The options `run` and `demo` share (the grasp, its verification, the model cache) and
/// the run they end with.

#include "pipeline/cli/dataset_options.h"
#include "pipeline/run.h"

namespace stablegrasp::cli {

struct RunOptions {
  pipeline::RunParams params;
  bool no_figures = false, no_cache = false, no_footprint = false, no_crease_check = false;
};

/// The grasp, verification and cache options of `cmd`, into `o`.
void AddRunOptions(CLI::App* cmd, RunOptions& o);

/// Runs the pipeline on o.params' dataset, prints the summary table and what was written; exit 0
/// when every scene and object got a grasp.
int RunAndSummarise(RunOptions& o, pipeline::BatchParams& batch);

}  // namespace stablegrasp::cli
