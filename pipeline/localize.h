#pragma once
/// @file `stablegrasp localize` and `stablegrasp evaluate` (pose part): products found and posed in
/// a dataset's scans, BOP19 CSV, and metrics against ground truth.

#include <functional>
#include <string>
#include <vector>

#include "perception/segmentation.h"
#include "registration/prior_registration.h"

namespace stablegrasp::pipeline {

struct LocalizeParams {
  std::string dataset_dir;
  std::string models_dir;   ///< Default: dataset_dir/models.
  std::string calibration;  ///< calibration.json; default: each scene's scene_cell.json.
  std::string out_dir;
  std::string split{"test"};
  perception::SegmentationParams segmentation;
  registration::PriorRegistrationParams registration;
};

struct LocalizeSummary {
  int scenes{0};
  int scenes_failed{0};
  int objects{0};
  int objects_found{0};
  double seconds{0};
};

/// Localizes every scene: one JSON per scene under out_dir/scenes/, out_dir/poses_bop19.csv
/// (scene_id,im_id,obj_id,score,R,t,time in BOP's units: mm, s) and out_dir/summary.json. A scene
/// that fails (missing files, no belt, no cell frame) is reported in its JSON and the others go on.
/// @throws core::InputError for an unreadable dataset or models folder.
LocalizeSummary LocalizeDataset(const LocalizeParams& params,
                                const std::function<void(int, int)>& progress = {});

struct PoseEvaluation {
  int objects{0};                 ///< Ground-truth objects.
  int identified{0};              ///< Matched by an estimate of the right model.
  int recalled{0};                ///< ... with MSSD < 0.1 diameter.
  double median_rotation_deg{0};  ///< Symmetry-aware, over identified objects.
  double median_translation_mm{0};
  double mean_add_mm{0}, mean_adds_mm{0}, mean_mssd_mm{0};
  std::string table;  ///< For the screen.
};

/// Compares out_dir/scenes/*.json with the dataset's ground truth (BOP definitions of ADD, ADD-S,
/// MSSD; symmetries from models_info.json) and writes out_dir/evaluation.json.
PoseEvaluation EvaluatePoses(const std::string& dataset_dir, const std::string& results_dir,
                             const std::string& split = "test");

}  // namespace stablegrasp::pipeline
