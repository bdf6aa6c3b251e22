#pragma once
/// @file `stablegrasp evaluate`, its pose part: the estimates of a localize or run output folder
/// against the dataset's ground truth (BOP definitions of ADD, ADD-S, MSSD; recall at MSSD < 0.1
/// of the diameter; identification).

#include <string>

namespace stablegrasp::evaluation {

struct PoseEvaluation {
  int objects{0};                 ///< Ground-truth objects.
  int identified{0};              ///< Matched by an estimate of the right model.
  int recalled{0};                ///< ... with MSSD < 0.1 diameter.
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
