#pragma once
/// @file `stablegrasp merge`: the output folders of the shards of one batch (localize, segment or
/// run with --shard i/N, e.g. a Slurm array) into one, as if one process had run them all.

#include <string>
#include <vector>

namespace stablegrasp::pipeline {

struct MergeResult {
  std::string command;  ///< localize, segment or run.
  int images{0};        ///< Images merged.
  int failed{0};        ///< ... of them failed (their JSONs say why).
  int internal_errors{0};
  std::vector<std::string> missing_shards;  ///< "i/N" of shards not given.
  std::vector<std::string> missing_images;  ///< Of the given shards, images without a result.
  bool complete() const { return missing_shards.empty() && missing_images.empty(); }
};

/// Merges `shard_dirs` into out_dir: scenes/*.json, labels/*.png, figures/*, poses_bop19.csv
/// (localize, run) and summary.json rebuilt from the scene JSONs (as the command builds it, with
/// "merged_from", "missing_shards", "missing_images"; "shard" = "merged"). Every file is written
/// beside and renamed.
/// @throws core::InputError for a folder without a summary (a shard not finished), shards of
/// different commands, parameters, versions or datasets (their fingerprints differ), two shards
/// with the same index or of different counts, an image in two shards, or out_dir among them.
MergeResult MergeShards(const std::vector<std::string>& shard_dirs, const std::string& out_dir);

}  // namespace stablegrasp::pipeline
