#pragma once
/// @file Files of the cell calibration: board descriptions, intrinsics, calibration.json, board
/// prints, grey images.

#include <nlohmann/json.hpp>
#include <optional>
#include <string>

#include "core/camera.h"
#include "core/image.h"
#include "datasets/tag_board.h"
#include "perception/cell_calibration.h"

namespace stablegrasp::pipeline {

/// Reads a board: our board.json ({family, tag_size, tags: [{id, X_CT}]}) or the "board" of a
/// generated scene_cell.json. @throws core::InputError naming the file and what is wrong.
datasets::TagBoard ReadBoard(const std::string& path);
void WriteBoard(const std::string& path, const datasets::TagBoard& board);

/// Reads intrinsics from camera.json ({fx, fy, cx, cy, width, height[, distortion]}), a BOP
/// scene_camera.json (cam_K of image `im_id`) or a calibration.json ("intrinsics"). BOP files carry
/// no size: width/height then come from `image_size` when given.
core::CameraIntrinsics ReadIntrinsics(const std::string& path,
                                      std::optional<Eigen::Vector2i> image_size = {},
                                      int im_id = 0);
nlohmann::json IntrinsicsToJson(const core::CameraIntrinsics& camera);

/// calibration.json: X_CK (4x4, m), intrinsics, per-tag residuals, RMS, tags used and ignored,
/// uncertainty, reliability with reason, and X_RC / X_RK when the robot base is known.
nlohmann::json CalibrationToJson(const perception::CellCalibration& calibration,
                                 const std::optional<core::Pose>& X_RC = {});
/// X_CK and intrinsics back from calibration.json. @throws core::InputError.
perception::CellCalibration ReadCalibration(const std::string& path);
/// The robot base X_RC from a cell config or calibration JSON, if it has one ("" gives none).
/// @throws core::InputError for a missing or corrupt file or a malformed X_RC.
std::optional<core::Pose> ReadRobotBase(const std::string& path);

/// 8-bit grey image (any format OpenCV reads; colour is converted). @throws core::InputError.
core::GrayImage ReadGrayImage(const std::string& path);

/// A printable board: tags on white at `dpi`, +y of the cell at the top; the sheet spans the
/// tags plus `margin` (m).
core::GrayImage RenderBoardImage(const datasets::TagBoard& board, double dpi, double margin = 0.01);
void WritePng(const std::string& path, const core::GrayImage& image);
/// A one-page PDF holding `image` at its physical size for `dpi`.
void WritePdf(const std::string& path, const core::GrayImage& image, double dpi);

}  // namespace stablegrasp::pipeline
