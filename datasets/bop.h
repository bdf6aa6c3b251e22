#pragma once
/// @file Datasets in the BOP layout (models in mm, per-scene JSON, 16-bit depth PNGs), plus the
/// cell extras of one `scene_cell.json` per scene. Reads public BOP datasets too.

#include <map>
#include <optional>
#include <string>
#include <vector>

#include "core/camera.h"
#include "core/image.h"
#include "datasets/products.h"
#include "datasets/scene.h"
#include "datasets/tag_board.h"

namespace stablegrasp::datasets {

/// Writes models/obj_NNNNNN.ply (mm, ids from 1) and models/models_info.json.
void WriteBopModels(const std::string& dataset_dir, const std::vector<PreparedModel>& models);

/// Writes one scene (a single view, im_id 0) under `scene_dir`: scene_camera.json, scene_gt.json,
/// scene_gt_info.json, depth/000000.png (uint16, depth_scale mm per unit), gray/000000.png,
/// mask_visib/000000_NNNNNN.png and scene_cell.json.
void WriteBopScene(const std::string& scene_dir, const Scene& scene, const SceneFrame& frame,
                   double depth_scale = 0.1);

/// One object's ground truth as read back.
struct GroundTruth {
  int obj_id{0};
  core::Pose X_KO{core::Pose::Identity()};  ///< m.
  std::optional<core::Pose> X_CO;           ///< From scene_cell.json when present.
  double visib_fract{-1};
};

/// The cell extras of a scene (scene_cell.json).
struct CellInfo {
  TagBoard board;
  Belt belt;
  core::Pose X_CK{core::Pose::Identity()};
};

/// One view of a scene as read back.
struct SceneView {
  std::string scene_dir;
  int scene_id{0};
  int im_id{0};
  core::CameraIntrinsics camera;
  double depth_scale{1.0};                ///< mm per depth unit.
  core::DepthImage depth;                 ///< m.
  core::GrayImage gray;                   ///< From gray/ (or rgb/ converted); empty when absent.
  std::vector<GroundTruth> ground_truth;  ///< Empty when scene_gt.json is absent.
  std::optional<CellInfo> cell;
};

/// The ground truth of view `im_id` (scene_gt.json, scene_gt_info.json, scene_cell.json objects);
/// empty when the scene has no scene_gt.json. Needs no image.
std::vector<GroundTruth> ReadBopGroundTruth(const std::string& scene_dir, int im_id = 0);

/// Reads view `im_id` of a scene folder (ours or a public BOP dataset's).
/// @throws core::InputError for missing or corrupt files, naming the file.
SceneView ReadBopScene(const std::string& scene_dir, int im_id = 0);

/// The scene folders of a dataset split, sorted. @throws core::InputError if there are none.
std::vector<std::string> ListBopScenes(const std::string& dataset_dir,
                                       const std::string& split = "test");

/// Model files by obj_id from models/ (obj_NNNNNN.ply).
std::map<int, std::string> ListBopModels(const std::string& dataset_dir);

/// The models of a BOP models folder (obj_NNNNNN.ply in mm, models_info.json for names and
/// symmetries: a continuous one about z, discrete ones), by obj_id.
/// @throws core::InputError for a folder without models, or a model that fails to load when
/// `skipped` is null; otherwise such a model is left out and "obj_NNNNNN.ply: why" appended there.
std::map<int, ProductModel> ReadBopModels(const std::string& models_dir,
                                          std::vector<std::string>* skipped = nullptr);

}  // namespace stablegrasp::datasets
