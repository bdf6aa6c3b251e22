#pragma once
/// @file `stablegrasp localize`: products found and posed in a dataset's scans, and the BOP19 CSV.

#include <string>

#include <nlohmann/json.hpp>

#include "pipeline/batch.h"
#include "pipeline/localization.h"

namespace stablegrasp::pipeline {

struct LocalizeSummary {
  int scenes{0};  ///< Images processed (or that failed).
  int scenes_failed{0};
  int internal_errors{0};  ///< Of the failed scenes, those by an internal error (exit code 4).
  int objects{0};
  int objects_found{0};
  int resumed{0};  ///< Images kept from an earlier run (--resume).
  double seconds{0};
  nlohmann::json failures = nlohmann::json::array();  ///< [{image, error}]
};

/// The BOP19 CSV rows (scene_id,im_id,obj_id,score,R,t,time; R row-major, t in mm, time in s,
/// each ending in a newline) of an image's JSON as localize and run write it (scene_id, im_id,
/// objects with found, obj_id, score, X_KO; timings_ms.total as the time); "" for a failed image.
std::string BopRowsFromJson(const nlohmann::json& image);

/// Localizes every image (ListBopImages: every image of every scene, or the targets): one JSON
/// per image out_dir/scenes/{scene:06d}_{im:06d}.json, its cluster labels out_dir/labels/ (same
/// name, uint16 PNG: k = the k-th cluster of the JSON), out_dir/poses_bop19.csv
/// (scene_id,im_id,obj_id,score,R,t,time in BOP's units: mm, s) and out_dir/summary.json. An image
/// that fails (missing files, no plane, no cell frame) is reported in its JSON and the summary,
/// and the others go on.
/// @throws core::InputError for an unreadable dataset or models folder.
/// `batch`: threads, resume, shard, progress (BatchParams); the summary is built from the
/// images' JSONs, so a resumed run reports the same as one that ran through.
LocalizeSummary LocalizeDataset(const LocalizeParams& params, const BatchParams& batch = {});

/// localize's summary from its images' JSONs (batch.results and counts): the counts, the BOP19
/// CSV (`csv`) and summary.json's counts (`summary_json`; the caller adds command, shard,
/// fingerprint, shard_images, cell_frame, sensor, seconds). Shared by localize and merge.
LocalizeSummary SummarizeLocalize(const BatchSummary& batch, std::string& csv,
                                  nlohmann::json& summary_json);

}  // namespace stablegrasp::pipeline
