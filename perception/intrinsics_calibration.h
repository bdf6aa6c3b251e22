#pragma once
/// @file Camera intrinsics from several views of a tag board (OpenCV calibrateCamera).

#include <string>
#include <vector>

#include "core/camera.h"
#include "datasets/tag_board.h"
#include "perception/tag_detection.h"

namespace stablegrasp::perception {

struct IntrinsicsCalibration {
  bool solved{false};
  std::string reason;
  core::CameraIntrinsics camera;
  double rms_px{0};
  int views_used{0};
};

/// Calibrates fx, fy, cx, cy and (when `distortion`) k1, k2, p1, p2, k3 from the board tags seen in
/// each view; views with fewer than 2 board tags are skipped. Needs >= 3 views.
IntrinsicsCalibration CalibrateIntrinsics(const std::vector<TagDetections>& views,
                                          const datasets::TagBoard& board, int width, int height,
                                          bool distortion = true);

}  // namespace stablegrasp::perception
