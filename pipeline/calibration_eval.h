#pragma once
/// @file Accuracy of the cell calibration on generated images, against the true X_CK.

#include <cstdint>
#include <string>
#include <vector>

namespace stablegrasp::pipeline {

struct CalibrationEvalRow {
  std::string camera;
  int tags{0};           ///< Board tags the solver may use.
  double gray_noise{0};  ///< Sigma of the grey-level noise.
  int scenes{0};
  int solved{0};
  int reliable{0};
  double median_translation_mm{0};
  double median_rotation_deg{0};
  double median_sigma_mm{0};  ///< Median reported 1-sigma position uncertainty (norm).
  double median_time_ms{0};   ///< Detection plus solve.
};

/// For each camera preset, count of usable tags and grey noise level: `scenes` generated scenes
/// (camera 0.6-1.0 m, blur on), calibrated and compared with the truth.
std::vector<CalibrationEvalRow> EvaluateCalibration(int scenes, uint64_t seed,
                                                    const std::vector<std::string>& cameras,
                                                    const std::vector<int>& tag_counts,
                                                    const std::vector<double>& noise_levels);

std::string FormatCalibrationEval(const std::vector<CalibrationEvalRow>& rows);

}  // namespace stablegrasp::pipeline
