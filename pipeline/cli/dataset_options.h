#pragma once
/// @file The options of the commands that walk a dataset's images (localize, segment, run, demo)
/// and their batches: shards, resume, the fingerprint of what made the outputs.

#include <nlohmann/json.hpp>
#include <string>

#include "pipeline/batch.h"
#include "pipeline/cell_frame.h"
#include "pipeline/cli/command.h"
#include "pipeline/localize.h"

namespace stablegrasp::cli {

/// The options of every command that walks a dataset's images: --oracle-camera-pose, --split,
/// --targets, --cell-frame.
void AddImageOptions(CLI::App* cmd, std::string& split, std::string& targets,
                     pipeline::CellFrameParams& frame);
/// --image-cuts and --segmenter.
void AddSegmenterOptions(CLI::App* cmd, perception::SegmentationParams& segmentation);
/// The options of every command that localizes (localize, run, demo).
void AddLocalizeOptions(CLI::App* cmd, pipeline::LocalizeParams& params);

/// The batch options of a dataset command (--jobs, --resume, --shard), kept with what they set.
struct BatchOptions {
  pipeline::BatchParams batch;
  std::string shard;
  BatchOptions() { batch.jobs = 0; }  // one per core
};
void AddBatchOptions(CLI::App* cmd, BatchOptions& options);
/// The shard (--shard, else the Slurm array task's) and the fingerprint of what made the outputs
/// (resume and merge compare it) of a dataset command on `dataset`.
void PrepareBatch(BatchOptions& options, const Invocation& invocation, const std::string& dataset,
                  const std::string& split, bool single_scene);

/// The summary line of each image that failed in a dataset command.
void PrintFailures(const nlohmann::json& failures);

}  // namespace stablegrasp::cli
