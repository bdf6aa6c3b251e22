#pragma once
/// @file The camera's pose in the cell from AprilTag detections of a board (OpenCV PnP).

#include <optional>
#include <string>
#include <vector>

#include "core/camera.h"
#include "datasets/tag_board.h"
#include "perception/tag_detection.h"

namespace stablegrasp::perception {

struct CellCalibrationParams {
  /// A pose is ambiguous (the planar two-fold ambiguity) when the second-best IPPE solution's
  /// reprojection error is less than this many times the best one's.
  double ambiguity_ratio{4.0};
  double distinct_angle{
      0.02};  ///< rad: closer planar solutions are the same pose, not an ambiguity.
  double distinct_shift{0.005};  ///< m, likewise.
  /// Above this overall reprojection RMS (px) the result is flagged unreliable.
  double max_rms_px{1.5};
  /// Above this 1-sigma camera-position uncertainty (m) the result is flagged unreliable (a single
  /// small or far tag gives centimetres).
  double max_position_sigma{0.005};
};

struct TagResidual {
  int id{0};
  double rms_px{0};
};

struct CellCalibration {
  bool solved{false};    ///< A pose was computed.
  bool reliable{false};  ///< Solved, not ambiguous, residuals small.
  std::string reason;    ///< Why not solved or not reliable; empty when reliable.
  core::Pose X_CK{core::Pose::Identity()};  ///< Camera in the cell (m).
  core::CameraIntrinsics camera;
  std::vector<int> tags_used;
  std::vector<int> tags_ignored;  ///< Detected but not on the board (or seen twice).
  std::vector<TagResidual> per_tag;
  double rms_px{0};
  /// 1-sigma uncertainty of the camera position in the cell (m) and of its orientation (rad,
  /// about the cell axes), from the Gauss-Newton covariance s^2 (J^T J)^-1.
  Eigen::Vector3d position_sigma{Eigen::Vector3d::Zero()};
  Eigen::Vector3d rotation_sigma{Eigen::Vector3d::Zero()};
  Eigen::Matrix<double, 6, 6> covariance{
      Eigen::Matrix<double, 6, 6>::Zero()};  ///< (rvec, tvec) of X_KC.
  /// Error ratio of the two distinct planar solutions (infinite when there is only one).
  double ambiguity{0};
  std::optional<core::Pose> alternative_X_CK;  ///< The other solution when ambiguous.
};

/// Solves the pose from all corners of all detected board tags at once (IPPE for the planar
/// ambiguity check, then Levenberg-Marquardt refinement); lens distortion is removed from the
/// corners first. Expected failures (no tags, no board tags) are values with a reason.
/// @throws core::InputError for an invalid board or intrinsics.
CellCalibration CalibrateCell(const TagDetections& detections, const datasets::TagBoard& board,
                              const core::CameraIntrinsics& camera,
                              const CellCalibrationParams& params = {});

}  // namespace stablegrasp::perception
