#pragma once
/// @file The image loop every dataset command shares: one error policy (an image that fails gets
/// an `error` in its JSON and in the summary's failure list; the batch goes on) and per-image
/// outputs written beside and renamed.

#include <exception>
#include <functional>
#include <optional>
#include <nlohmann/json.hpp>
#include <string>

#include "core/image.h"
#include "datasets/bop.h"

namespace stablegrasp::pipeline {

/// A deterministic share of a dataset's images: the k-th image (by name, over the images and
/// the problems of the list) belongs to shard k mod count.
struct Shard {
  int index{0};
  int count{1};
  std::string ToString() const;  ///< "index/count"
};
/// "i/N" with 0 <= i < N. @throws core::InputError otherwise ("3/2", "0/0", "a/b").
Shard ParseShard(const std::string& text);
/// The shard of a Slurm array task: SLURM_ARRAY_TASK_ID minus SLURM_ARRAY_TASK_MIN (0 when
/// unset) of SLURM_ARRAY_TASK_COUNT; nothing when the variables are not set.
/// @throws core::InputError when they are set but do not make a shard.
std::optional<Shard> ShardFromEnvironment();
/// The images and problems of `list` in shard `shard`.
datasets::BopImageList TakeShard(const datasets::BopImageList& list, const Shard& shard);

/// What identifies a dataset's images wherever it lies: a hash of its split's scene folder names
/// and their scene_camera.json files (or of one scene folder's, with `one_scene`). Shards and
/// resumed runs of one dataset agree on it; two generated datasets differ (their cameras do). A
/// scene folder's starts with "scene-".
std::string DatasetId(const std::string& dir, const std::string& split, bool one_scene = false);

struct BatchParams {
  /// Images processed at once, each on its own thread sharing the read-only models; 0 = one per
  /// core. The outputs do not depend on it (but the timings).
  int jobs{1};
  /// Keep the images whose outputs are complete and valid (their JSON parses, says ok, carries
  /// this batch's fingerprint, and outputs_complete agrees); process the others.
  bool resume{false};
  /// What made the outputs: command, parameters, version. Written into every image's JSON as
  /// "fingerprint"; a resumed image must carry the same.
  std::string fingerprint;
  /// This process's share of the images (--shard i/N, or a Slurm array task's).
  Shard shard;
  /// Per image name, whether its other outputs (label image, ...) are there.
  std::function<bool(const std::string&)> outputs_complete;
  /// (done, total) once before the work (done = the images kept by resume) and after each image,
  /// from one thread at a time.
  std::function<void(int, int)> progress;
};

struct BatchSummary {
  int images{0};
  int failed{0};
  /// Of the failed, those that failed by an internal error (a bug, memory, the disk: anything but
  /// core::InputError), marked "internal_error": true in their JSON.
  int internal_errors{0};
  int resumed{0};  ///< Images kept from an earlier run (BatchParams::resume).
  nlohmann::json failures = nlohmann::json::array();  ///< [{image, error}]
  /// Every image's JSON as written (or kept), by image name: what the command's summary is built
  /// from, so a resumed batch reports the same as one that ran through.
  std::vector<nlohmann::json> results;
  std::vector<std::string> names;  ///< The images (and problems) of the batch, by name.
  double seconds{0};
};

/// What every dataset command's summary.json says of its batch: command, shard, fingerprint and
/// shard_images (what resume and merge read back).
void AddBatchKeys(nlohmann::json& summary, const std::string& command, const BatchParams& params,
                  const BatchSummary& batch);

/// A batch's counts and failures from its images' JSONs (results, by name as ForEachImage
/// writes them): for a summary rebuilt from a folder (merge).
BatchSummary SummarizeResults(std::vector<nlohmann::json> results);

/// Puts the error of an image that threw `e` into its JSON: "error" with the reason, and for
/// anything but core::InputError "internal error: ..." and "internal_error": true.
void SetImageError(nlohmann::json& j, const std::exception& e);

/// summary["wall_clock_cap_images"]: the images whose registration the wall-clock safety net
/// ended (their JSON's "wall_clock_cap"), only when there are any.
void AddWallClockCap(nlohmann::json& summary, const BatchSummary& batch);

/// Calls `process` on every image of `list` in params.shard (params.jobs at once) and writes what it returns (ok:
/// true added, and the image's name, scene, ids and the fingerprint) to
/// out_dir/scenes/{scene:06d}_{im:06d}.json, written beside and renamed; an image whose `process`
/// throws core::InputError, or that the list could not give (list.problems), gets {"ok": false,
/// "error": why} there instead; one whose `process` throws anything else {"ok": false, "error":
/// "internal error: ...", "internal_error": true} (the batch goes on). `process` may set
/// "ok": false itself (with an "error", and "internal_error" when it caught one). `process` runs
/// on several threads at once when params.jobs > 1: it must not share mutable state.
BatchSummary ForEachImage(const datasets::BopImageList& list, const std::string& out_dir,
                          const std::function<nlohmann::json(const datasets::BopImage&)>& process,
                          const BatchParams& params = {});

}  // namespace stablegrasp::pipeline
