#pragma once
/// @file Datasets in the BOP layout (models in mm, per-scene JSON, 16-bit depth PNGs), plus the
/// cell extras of one `scene_cell.json` per scene. Reads public BOP datasets too.

#include <map>
#include <optional>
#include <string>
#include <vector>

#include "core/camera.h"
#include "core/image.h"
#include "datasets/scene_data.h"
#include "geometry/model.h"
#include "datasets/tag_board.h"

namespace stablegrasp::datasets {

/// Writes models/obj_NNNNNN.ply (mm, ids from 1) and models/models_info.json.
void WriteBopModels(const std::string& dataset_dir, const std::vector<geometry::PreparedModel>& models);

/// Writes one scene (a single view, im_id 0) under `scene_dir`: scene_camera.json, scene_gt.json,
/// scene_gt_info.json, depth/000000.png (uint16, depth_scale mm per unit), gray/000000.png,
/// mask_visib/000000_NNNNNN.png and scene_cell.json. With `world_pose`, scene_camera.json also
/// gives the true camera pose as BOP's cam_R_w2c / cam_t_w2c (the cell is the world), and
/// scene_cell.json says that this world pose is the truth (SceneView::world_is_truth): an oracle.
void WriteBopScene(const std::string& scene_dir, const Scene& scene, const SceneFrame& frame,
                   double depth_scale = 0.1, bool world_pose = false);

/// One object's ground truth as read back.
struct GroundTruth {
  int obj_id{0};
  core::Pose X_KO{core::Pose::Identity()};  ///< m.
  std::optional<core::Pose> X_CO;           ///< From scene_cell.json when present.
  double visib_fract{-1};
};

/// The cell's configuration as a scene's scene_cell.json gives it: the tag board and the belt.
/// Never a pose of the truth (its X_CK and objects are ground truth: ReadTrueCameraPose,
/// ReadBopGroundTruth).
struct CellInfo {
  TagBoard board;
  geometry::Belt belt;  ///< With its bin (scene_cell.json's "bin") when it has one.
};

/// One view of a scene as read back: observations only (what a sensor and the cell's
/// configuration give), never the truth.
struct SceneView {
  std::string scene_dir;
  int scene_id{0};
  int im_id{0};
  core::CameraIntrinsics camera;
  double depth_scale{1.0};  ///< mm per depth unit.
  core::DepthImage depth;   ///< m.
  core::GrayImage gray;     ///< From gray/ (or rgb/ converted); empty when absent.
  std::optional<CellInfo> cell;
  /// The camera's pose in the dataset's world, when scene_camera.json gives it (cam_R_w2c,
  /// cam_t_w2c): a calibration the dataset publishes.
  std::optional<core::Pose> X_WK;
  /// The world pose is the generator's true camera pose (scene_cell.json says so): a cell frame
  /// from it is an oracle.
  bool world_is_truth{false};
};

/// The ground truth of view `im_id` (scene_gt.json, scene_gt_info.json, scene_cell.json objects);
/// empty when the scene has no scene_gt.json. Needs no image. For evaluation only.
/// @throws core::InputError for a malformed file, naming it.
std::vector<GroundTruth> ReadBopGroundTruth(const std::string& scene_dir, int im_id = 0);

/// The generator's true camera pose in the cell (scene_cell.json's X_CK), when there is one. For
/// evaluation and named ablations only. @throws core::InputError for a malformed file.
std::optional<core::Pose> ReadTrueCameraPose(const std::string& scene_dir);

/// The cell's configuration from a scene's scene_cell.json (board and belt only; never its truth),
/// or nothing when the file is absent. @throws core::InputError for a corrupt file.
std::optional<CellInfo> ReadCellInfo(const std::string& scene_dir);

/// Reads view `im_id` of a scene folder (ours or a public BOP dataset's): scene_camera.json's
/// entry for that image (cam_K, depth_scale, cam_dist, cam_R_w2c / cam_t_w2c), depth/, gray/ or
/// rgb/ (png, jpg, tif), scene_cell.json's configuration. The scene id is the folder's name.
/// @throws core::InputError for missing or corrupt files, naming the file.
SceneView ReadBopScene(const std::string& scene_dir, int im_id = 0);

/// The scene folders of a dataset split, sorted. @throws core::InputError if there are none.
std::vector<std::string> ListBopScenes(const std::string& dataset_dir,
                                       const std::string& split = "test");

/// One image of a dataset.
struct BopImage {
  std::string scene_dir;
  int scene_id{0};
  int im_id{0};
  std::string name() const;  ///< "{scene_id:06d}_{im_id:06d}", the name of its outputs.
};
struct BopImageList {
  std::vector<BopImage> images;  ///< By scene id, then image id.
  /// Images or scenes that cannot be processed, each with why: a scene folder whose name is not
  /// a number or whose scene_camera.json is corrupt, a target naming a scene or image that does
  /// not exist. A batch reports them and goes on.
  std::vector<std::pair<std::string, std::string>> problems;  ///< (name, why)
};
/// Every image a scene folder's scene_camera.json lists.
BopImageList ListSceneImages(const std::string& scene_dir);

/// Every image listed in each scene's scene_camera.json of the split or, with `targets_file`
/// (BOP's test_targets_bop19.json: [{scene_id, im_id, ...}]), only those.
/// @throws core::InputError when the split has no scenes or the targets file is unreadable.
BopImageList ListBopImages(const std::string& dataset_dir, const std::string& split = "test",
                           const std::string& targets_file = "");

/// Model files by obj_id from models/ (obj_NNNNNN.ply).
std::map<int, std::string> ListBopModels(const std::string& dataset_dir);

/// The models of a BOP models folder (obj_NNNNNN.ply in mm, models_info.json for names and
/// symmetries: a continuous one about z, discrete ones), by obj_id.
/// @throws core::InputError for a folder without models, or a model that fails to load when
/// `skipped` is null; otherwise such a model is left out and "obj_NNNNNN.ply: why" appended there.
/// Models whose models_info.json entry holds something not used (a continuous symmetry about
/// another axis) are read, and "obj_NNNNNN.ply: why" appended to `warnings` when given.
std::map<int, geometry::ProductModel> ReadBopModels(const std::string& models_dir,
                                          std::vector<std::string>* skipped = nullptr,
                                          std::vector<std::string>* warnings = nullptr);

}  // namespace stablegrasp::datasets
