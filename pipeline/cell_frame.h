#pragma once
/// @file Where a scan's cell frame comes from: a calibration file, the scene's tag image, the
/// dataset's published camera pose (BOP cam_R_w2c / cam_t_w2c), the support plane measured in the
/// depth, or (named ablations only) the generator's true camera pose.

#include <nlohmann/json.hpp>
#include <optional>
#include <string>

#include "datasets/bop.h"
#include "perception/cell_calibration.h"
#include "perception/tag_detection.h"

namespace stablegrasp::pipeline {

struct CellFrameParams {
  /// "auto": the calibration file when given, else the tag image when the scene has a board
  /// (scene_cell.json; no tag image is then an error), else the dataset's camera pose (world)
  /// when it has one, else the plane; or one of "calibration", "tags", "world", "plane", "oracle"
  /// (the generator's true X_CK: an ablation, never a result).
  std::string source{"auto"};
  std::optional<perception::CellCalibration> calibration;  ///< For "calibration" (and "auto").
  std::string calibration_path;                            ///< Its file, for messages.
  perception::TagDetectorParams detector;
  double plane_distance{0.004};  ///< m, for "plane".
};

/// The names `source` takes.
inline constexpr const char* kCellFrameSources = "auto, calibration, tags, world, plane, oracle";

struct CellFrame {
  core::Pose X_CK{core::Pose::Identity()};
  std::string source;     ///< Which one was used.
  nlohmann::json report;  ///< source, and for tags: reliable, tags, rms_px, position_sigma_mm.
};

/// The cell frame of one scan. @throws core::InputError when the asked-for source cannot give
/// one (no tags seen, no plane in view, a calibration made for another camera), saying why.
CellFrame ChooseCellFrame(const datasets::SceneView& view, const CellFrameParams& params);

/// The same frame measured from the depth alone (the dominant plane facing the camera).
/// @throws core::InputError when there is no plane in view.
CellFrame PlaneCellFrame(const datasets::SceneView& view, double plane_distance = 0.004);

}  // namespace stablegrasp::pipeline
