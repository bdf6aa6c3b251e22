#pragma once
/// @file `stablegrasp localize` and `stablegrasp evaluate` (pose part): products found and posed in
/// a dataset's scans, BOP19 CSV, and metrics against ground truth.

#include <functional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "datasets/bop.h"
#include "datasets/scene.h"
#include "perception/segmentation.h"
#include "registration/prior_registration.h"

namespace stablegrasp::pipeline {

/// $XDG_CACHE_HOME/stablegrasp, else $HOME/.cache/stablegrasp, else "" (no cache).
std::string DefaultCacheDir();

struct LocalizeParams {
  std::string dataset_dir;
  std::string models_dir;   ///< Default: dataset_dir/models.
  std::string calibration;  ///< calibration.json; default: each scene's scene_cell.json.
  std::string out_dir;
  std::string split{"test"};
  /// Where the model library is cached (DefaultCacheDir() unless set); "" disables the cache.
  std::string cache_dir{DefaultCacheDir()};
  perception::SegmentationParams segmentation;
  registration::PriorRegistrationParams registration;
};

struct LocalizeSummary {
  int scenes{0};
  int scenes_failed{0};
  int objects{0};
  int objects_found{0};
  double seconds{0};
};

/// The models of a BOP models folder, prepared for registration and planning (a model that fails
/// to load or has no stable resting pose is skipped with a warning on stderr).
struct LoadedModels {
  std::vector<datasets::PreparedModel> prepared;
  std::vector<int> ids;  ///< BOP obj_id of each.
};
/// @throws core::InputError when no model is usable.
LoadedModels LoadModels(const std::string& models_dir);

/// One product found (or a cluster that matched nothing) in a scan.
struct LocalizedObject {
  int cluster{0};
  int part{0};   ///< Index among the products a touching cluster was split into ...
  int parts{1};  ///< ... and their number.
  int points{0};  ///< Of the cluster.
  registration::PriorRegistration registration;
  double time_ms{0};  ///< Registration time (a split cluster's shared among its parts).
};

struct SceneLocalization {
  perception::Segmentation segmentation;
  std::vector<LocalizedObject> objects;
  double segment_ms{0}, register_ms{0};
};

/// Segments one scan (cell frame through X_CK; the belt size from the scene's cell info when it
/// has one) and registers every cluster, splitting touching products.
SceneLocalization LocalizeScene(const datasets::SceneView& view, const core::Pose& X_CK,
                                const registration::ModelLibrary& library,
                                const LocalizeParams& params);

/// The JSON of one object: cluster, part, points, found, fitness, inlier_rmse, verification,
/// score, runner_up_score, time_ms, and when a model was tried obj_id (null unless found),
/// best_model, X_CO, X_KO; reason when not found.
nlohmann::json LocalizedObjectToJson(const LocalizedObject& object,
                                     const registration::ModelLibrary& library,
                                     const core::Pose& X_CK);

/// The BOP19 CSV rows (scene_id,im_id,obj_id,score,R,t,time; R row-major, t in mm, time in s)
/// of a scene's found objects, each ending in a newline.
std::string BopRows(const datasets::SceneView& view, const SceneLocalization& localization,
                    const registration::ModelLibrary& library, const core::Pose& X_CK,
                    double seconds);

/// About 1,500 of the mesh's vertices (every k-th): the points pose errors are computed over.
core::Points3 PoseErrorPoints(const core::TriangleMesh& mesh);

/// Pose errors of an estimate against the truth, BOP definitions, over `points` of the model
/// (object frame, m) with its symmetries.
struct PoseErrors {
  double rotation_deg{0};  ///< Symmetry-aware.
  double translation_mm{0};
  double add_mm{0}, adds_mm{0}, mssd_mm{0};
  /// The symmetry S (object frame) for which X_truth * S is nearest the estimate (by MSSD).
  core::Pose symmetry{core::Pose::Identity()};
};
PoseErrors ComparePoses(const core::Points3& points, const datasets::Symmetry& symmetry,
                        const core::Pose& X_estimate, const core::Pose& X_truth);

/// Localizes every scene: one JSON per scene under out_dir/scenes/, out_dir/poses_bop19.csv
/// (scene_id,im_id,obj_id,score,R,t,time in BOP's units: mm, s) and out_dir/summary.json. A scene
/// that fails (missing files, no belt, no cell frame) is reported in its JSON and the others go on.
/// @throws core::InputError for an unreadable dataset or models folder.
LocalizeSummary LocalizeDataset(const LocalizeParams& params,
                                const std::function<void(int, int)>& progress = {});

struct PoseEvaluation {
  int objects{0};                 ///< Ground-truth objects.
  int identified{0};              ///< Matched by an estimate of the right model.
  int recalled{0};                ///< ... with MSSD < 0.1 diameter.
  double median_rotation_deg{0};  ///< Symmetry-aware, over identified objects.
  double median_translation_mm{0};
  double mean_add_mm{0}, mean_adds_mm{0}, mean_mssd_mm{0};
  std::string table;  ///< For the screen.
};

/// Compares out_dir/scenes/*.json with the dataset's ground truth (BOP definitions of ADD, ADD-S,
/// MSSD; symmetries from models_info.json) and writes out_dir/evaluation.json.
PoseEvaluation EvaluatePoses(const std::string& dataset_dir, const std::string& results_dir,
                             const std::string& split = "test");

}  // namespace stablegrasp::pipeline
