#pragma once
/// @file The localization stage, shared by `localize` and `run`: one scan segmented in its cell
/// frame and every cluster registered (touching products split, surfaces apart in depth merged),
/// within the image's budget.

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "datasets/bop.h"
#include "perception/segmentation.h"
#include "pipeline/cell_frame.h"
#include "registration/model_loader.h"
#include "registration/prior_registration.h"

namespace stablegrasp::pipeline {

struct LocalizeParams {
  std::string dataset_dir;
  std::string models_dir;   ///< Default: dataset_dir/models (models_eval/ with models_eval).
  bool models_eval{false};  ///< BOP's models_eval/ instead of models/.
  std::string calibration;  ///< calibration.json (a fixed camera); see frame.source.
  std::string out_dir;
  std::string split{"test"};
  std::string targets;  ///< BOP test_targets_bop19.json: only those images.
  /// Where each image's cell frame comes from (auto: calibration, tags, world, plane).
  CellFrameParams frame;
  /// The depth sensor registration's likelihood and segmentation's thresholds assume:
  /// a perception::SensorProfile name, or "fit" (kinect-v1 scaled to the support plane's noise).
  std::string sensor{"kinect-v1"};
  /// ms per image (reading it, its cell frame and segmentation included) shared among its
  /// clusters by their points, largest first; each keeps its best verified pose when its share
  /// runs out (budget_cut), and a cluster reached after the budget is reported as cut, not
  /// registered. <= 0: no budget (then the results do not depend on the machine's speed).
  double time_budget_ms{1000};
  /// Share of the budget one product may take at most (the whole cluster's search, then each
  /// product split off a touching cluster: registration's max_product_ms).
  double max_product_share{0.2};
  /// Clusters seeing less than this share of the smallest face of every model's bounding box are
  /// skipped (reported, not registered).
  double min_cluster_share{0.1};
  /// A cluster with points no model explains is registered again together with each cluster
  /// within merge_gap of it in the top view, and the two become one when that explains more (a
  /// product whose visible surfaces are apart in depth: an L bracket on its side, its upright
  /// arm's top seen without the wall that joins it to the lower arm). 0: off.
  double merge_gap{0.005};
  /// Where the model library is cached (DefaultCacheDir() unless set); "" disables the cache.
  std::string cache_dir{registration::DefaultCacheDir()};
  perception::SegmentationParams segmentation;
  registration::PriorRegistrationParams registration;
};

/// One product found (or a cluster that matched nothing) in a scan.
struct LocalizedObject {
  int cluster{0};
  int part{0};   ///< Index among the products a touching cluster was split into ...
  int parts{1};  ///< ... and their number.
  int points{0};  ///< Of the cluster.
  registration::PriorRegistration registration;
  double time_ms{0};  ///< Registration time (a split cluster's shared among its parts).
  /// Segmentation clusters this cluster was made of (LocalizeParams::merge_gap), 1 for most.
  int joined_clusters{1};
};

struct SceneLocalization {
  perception::Segmentation segmentation;
  perception::SensorProfile sensor;
  std::vector<LocalizedObject> objects;
  double segment_ms{0}, register_ms{0};
  /// The registration's work (core::WorkClock, ms of the reference machine): what the budget
  /// counts.
  double work_ms{0};
  /// The wall-clock safety net ended the registration (the budget in work had not).
  bool wall_cap_hit{false};
};

/// Segments one scan (cell frame through X_CK; the belt size from the scene's cell info when it
/// has one) and registers every cluster, splitting touching products. The sensor profile
/// (params.sensor, "fit" from the plane's residuals) is recorded in `sensor`. The time budget
/// (params.time_budget_ms) is counted in work (core::WorkClock), so the same scan gives the same
/// result at any machine load; reading the image and segmenting it count as a fixed cost per
/// pixel; a wall-clock cap of a few budgets stays as a safety net (wall_cap_hit).
SceneLocalization LocalizeScene(const datasets::SceneView& view, const core::Pose& X_CK,
                                const registration::ModelLibrary& library,
                                const LocalizeParams& params);

/// The JSON of one object: cluster, part, points, found, fitness, inlier_rmse, verification,
/// score, runner_up_score, time_ms, and when a model was tried obj_id (null unless found),
/// best_model, X_CO, X_KO; reason when not found.
nlohmann::json LocalizedObjectToJson(const LocalizedObject& object,
                                     const registration::ModelLibrary& library,
                                     const core::Pose& X_CK);

/// ChooseCellFrame, then LocalizeScene in that frame; when the frame is a dataset's world
/// (cam_R_w2c, chosen by "auto") and no support plane shows in it (a world that is not level
/// with the table), the measured plane's frame instead, noted in the frame's report. Shared by
/// localize and run.
struct FramedLocalization {
  CellFrame cell;
  SceneLocalization localization;
  double frame_ms{0};  ///< Choosing (calibrating) the frame, the fallback's included.
};
FramedLocalization LocalizeInCellFrame(const datasets::SceneView& view,
                                       const CellFrameParams& frame,
                                       const registration::ModelLibrary& library,
                                       const LocalizeParams& params);

}  // namespace stablegrasp::pipeline
