#pragma once
/// @file `stablegrasp evaluate`, its pose part: the estimates of a localize or run output folder
/// against the dataset's ground truth (BOP definitions of ADD, ADD-S, MSSD; recall at MSSD < 0.1
/// of the diameter; identification).

#include <string>

namespace stablegrasp::evaluation {

/// The visible share from which an object counts in PoseEvaluation's visible_* counts.
constexpr double kVisibleShare = 0.5;

struct PoseEvaluation {
  int objects{0};                 ///< Ground-truth objects.
  int identified{0};              ///< Matched by an estimate of the right model.
  int recalled{0};                ///< ... with MSSD < 0.1 diameter.
  /// Objects at least kVisibleShare visible (scene_gt_info's visib_fract; an object without it
  /// counts), and those recalled: a pile's measure, where the hidden ones cannot be found.
  int visible_objects{0}, visible_recalled{0};
  double median_rotation_deg{0};  ///< Symmetry-aware, over identified objects.
  double median_translation_mm{0};
  double mean_add_mm{0}, mean_adds_mm{0}, mean_mssd_mm{0};
  std::string table;  ///< For the screen.
};

/// Compares out_dir/scenes/*.json with the dataset's ground truth, image by image (BOP
/// definitions of ADD, ADD-S, MSSD; symmetries from models_info.json) and writes
/// out_dir/evaluation.json. An image whose ground truth is malformed is listed in "failures".
PoseEvaluation EvaluatePoses(const std::string& dataset_dir, const std::string& results_dir,
                             const std::string& split = "test");

}  // namespace stablegrasp::evaluation
