#pragma once
/// @file A generated scene's truth and images as the BOP writer writes them: the belt, the tag
/// board, the camera and the products' poses; the rendered depth, grey image and masks.

#include <array>
#include <optional>
#include <vector>

#include "core/camera.h"
#include "core/image.h"
#include "datasets/tag_board.h"
#include "geometry/model.h"

namespace stablegrasp::datasets {

struct SceneObject {
  int model{0};         ///< Index into the model list.
  int resting_pose{0};  ///< Index into the model's resting poses; -1 in a pile (no resting pose).
  core::Pose X_CO{core::Pose::Identity()};
};

struct Scene {
  geometry::Belt belt;  ///< With a pile's bin.
  TagBoard board;
  core::CameraIntrinsics camera;
  core::Pose X_CK{core::Pose::Identity()};  ///< Camera in the cell.
  std::vector<SceneObject> objects;
};

/// Everything rendered for one scene view.
struct SceneFrame {
  core::DepthImage depth_true;               ///< m, exact.
  core::DepthImage depth;                    ///< m, with the sensor model (or exact).
  core::GrayImage gray;                      ///< Grey image with the tag board.
  core::LabelImage labels;                   ///< Object index per pixel, -1 elsewhere.
  std::vector<int> px_count_all;             ///< Pixels of each object rendered alone.
  std::vector<std::array<int, 4>> bbox_obj;  ///< x, y, w, h of each object rendered alone.
};

}  // namespace stablegrasp::datasets
