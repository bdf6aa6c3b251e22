#include "pipeline/cli/dataset_options.h"

#include <cstdio>
#include <set>

#include "perception/sensor_profile.h"

namespace stablegrasp::cli {

void AddImageOptions(CLI::App* cmd, std::string& split, std::string& targets,
                     pipeline::CellFrameParams& frame) {
  auto* oracle = cmd->add_flag_callback(
      "--oracle-camera-pose", [&frame] { frame.source = "oracle"; },
      "Ablations only: the generator's true camera pose (= --cell-frame oracle; named in the "
      "summary)");
  cmd->add_option("--split", split, "Dataset split")->capture_default_str();
  cmd->add_option("--targets", targets,
                  "Only the images of this BOP targets file (test_targets_bop19.json)");
  cmd->add_option("--cell-frame", frame.source,
                  std::string("Where each image's cell frame comes from: ") +
                      pipeline::kCellFrameSources +
                      " (auto: --calibration, else the tag image with scene_cell.json's board, "
                      "else BOP's cam_R_w2c/cam_t_w2c, else the support plane in the depth; "
                      "oracle: the generator's true pose, for ablations only)")
      ->capture_default_str()
      ->excludes(oracle);
}

void AddSegmenterOptions(CLI::App* cmd, perception::SegmentationParams& seg) {
  cmd->add_flag_callback(
      "--image-cuts", [&seg] { seg.convex.image_cuts.enabled = true; },
      "Also cut segments along the grey image's edges where they continue a depth crease (two "
      "boxes face to face; off by default)");
  cmd->add_option("--segmenter", seg.method,
                  "What cuts the points above the support plane into objects: convex (surface "
                  "patches joined across convex boundaries, cut at concave ones), lccp (PCL's "
                  "supervoxels and LCCP, the baseline), crease (surfaces cut at concave creases "
                  "found pixel by pixel, the earlier method)")
      ->check(CLI::IsMember({"convex", "lccp", "crease"}))
      ->capture_default_str();
}

void AddLocalizeOptions(CLI::App* cmd, pipeline::LocalizeParams& params) {
  std::string sensors;
  for (const auto& n : perception::SensorProfile::Names())
    sensors += (sensors.empty() ? "" : "|") + n;
  AddSegmenterOptions(cmd, params.segmentation);
  cmd->add_option("--sensor", params.sensor, "Depth sensor profile (" + sensors + ")")
      ->capture_default_str();
  cmd->add_option("--time-budget-ms", params.time_budget_ms,
                  "Per image (reading it and segmentation included), shared among its "
                  "clusters; counted in work, so results do not depend on the machine's load, "
                  "with a wall-clock cap at 5x (0: none)")
      ->capture_default_str();
  cmd->add_option("--max-tilt-deg", params.registration.max_tilt_deg,
                  "Largest lean from a resting pose the refinement may find (0: none)")
      ->capture_default_str();
  cmd->add_flag_callback(
      "--no-half-turn", [&params] { params.registration.half_turn = false; },
      "Do not try each winner's twins, turned half round about the vertical or turned over "
      "(for ablations)");
  cmd->add_flag_callback(
      "--no-point-pairs", [&params] { params.registration.point_pair_fallback = false; },
      "Do not try point pair features on a cluster no resting pose explains, or explains only "
      "roughly (FPFH features are tried instead; for ablations)");
  cmd->add_option("--merge-gap", params.merge_gap,
                  "A cluster no model explains is registered again with each cluster this close "
                  "(m, top view), kept joined when that explains more (0: off)")
      ->check(CLI::Range(0.0, 0.05))
      ->capture_default_str();
}

void AddBatchOptions(CLI::App* cmd, BatchOptions& o) {
  cmd->add_option("--jobs", o.batch.jobs,
                  "Images processed at once, sharing the models (0: one per core); the "
                  "outputs are the same whatever the number (but timings)")
      ->check(CLI::Range(0, 256))
      ->capture_default_str();
  cmd->add_flag("--resume", o.batch.resume,
                "Keep the images of --out whose outputs are complete and were made by the "
                "same command, parameters, version and dataset; process the rest");
  cmd->add_option("--shard", o.shard,
                  "i/N: only the images k with k mod N = i (by name) [default: the Slurm "
                  "array task's, from SLURM_ARRAY_TASK_ID and SLURM_ARRAY_TASK_COUNT]");
}

namespace {

/// What made a dataset command's outputs, for --resume and merge: the version and the command
/// line without the options that do not change the results (--out, --jobs, --resume, --shard,
/// the model cache's) and without the dataset's path (DatasetId stands for it, wherever the
/// dataset lies).
std::string Fingerprint(const Invocation& invocation) {
  static const std::set<std::string> with_value = {"--out",     "--jobs",  "--shard",
                                                   "--dataset", "--scene", "--cache-dir"};
  std::string out = std::string("stablegrasp ") + STABLEGRASP_VERSION;
  for (int i = 1; i < invocation.argc; ++i) {
    const std::string a = invocation.argv[i];
    const std::string name = a.substr(0, a.find('='));
    if (name == "--resume" || name == "--no-cache") continue;
    if (with_value.count(name) != 0) {
      if (a.find('=') == std::string::npos) ++i;  // its value is the next word
      continue;
    }
    out += " " + a;
  }
  return out;
}

}  // namespace

void PrepareBatch(BatchOptions& o, const Invocation& invocation, const std::string& dataset,
                  const std::string& split, bool single_scene) {
  if (!o.shard.empty())
    o.batch.shard = pipeline::ParseShard(o.shard);
  else if (const auto env = pipeline::ShardFromEnvironment())
    o.batch.shard = *env;
  o.batch.fingerprint =
      Fingerprint(invocation) + " dataset " + pipeline::DatasetId(dataset, split, single_scene);
}

void PrintFailures(const nlohmann::json& failures) {
  for (const auto& f : failures)
    std::printf("  failed %s: %s\n", f.at("image").get<std::string>().c_str(),
                f.at("error").get<std::string>().c_str());
}

}  // namespace stablegrasp::cli
