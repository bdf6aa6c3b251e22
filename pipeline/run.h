#pragma once
/// @file `stablegrasp run` and `stablegrasp demo`: the product's main job. A scan of the conveyor
/// in; for every product a pose-aware grasp the robot can execute out (cell and robot frames),
/// with its fingertips' accessibility verified by Embree against the whole scene.

#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "grasp/accessibility.h"
#include "grasp/planner.h"
#include "perception/tag_detection.h"
#include "evaluation/grasps.h"
#include "pipeline/batch.h"
#include "pipeline/localization.h"

namespace stablegrasp::pipeline {

struct RunParams {
  std::string dataset_dir;  ///< A BOP dataset (every scene of `split`) ...
  std::string scene_dir;    ///< ... or one scene folder.
  std::string models_dir;   ///< Default: the dataset's models/ (a scene's ../../models).
  /// calibration.json; default: computed per scene from its tag image (gray/) and board.
  std::string calibration;
  /// Cell config JSON with the robot base X_RC; default: the calibration file's X_RC, else the
  /// robot frame is the cell frame (reported as such).
  std::string cell_config;
  std::string out_dir;
  std::string split{"test"};
  int fingers{3};
  double mu{0.5};
  /// The planner's friction cones use mu x friction_margin, so that a grasp planned on an
  /// estimated pose stays closed at the true one; epsilon is reported with the full mu.
  double friction_margin{0.8};
  double density{1000};  ///< kg/m^3, for the mass behind the finger forces.
  /// Keep each node's friction cone against how far the normal its fingertip meets may turn
  /// (grasp::Footprint); false plans with full cones at every node.
  bool footprint{true};
  /// Nodes of a model where the fingertip sphere nearly meets a concave crease's second face
  /// (grasp::Footprint::crease) are not planned on: under a fraction of a millimetre of pose
  /// error the fingertip lands on that face instead. false: planned on, their cones not
  /// narrowed for it either (for comparison).
  bool crease_check{true};
  /// The final verification lands the fingertips again on the object moved by this many small
  /// rigid motions (seeded by `seed` and the object; each a turn of perturbation_deg about a
  /// random axis through the object and a shift of perturbation_mm): the grasp must close in
  /// every one, as it must at the true pose, which the estimate misses by about so much. 0: off
  /// (the default: no gain measured, docs/results.md, the main job in its archive).
  int pose_perturbations{0};
  /// The final verification's landed closure (and each perturbation's) must reach this epsilon,
  /// not only the planner's min_epsilon: a grasp that closes only marginally where its fingertips
  /// land on the estimate opens under the pose's error (docs/results.md, the main job in its
  /// archive).
  double min_landed_epsilon{0.01};
  /// A grasp the verification turns down takes the nodes within a fingertip's width of its
  /// failing contacts out, and the planner goes again, at most this many times.
  int max_replans{6};
  /// The final verification lands the fingertips on the product in each of the registration's
  /// alternative poses too (PriorRegistration::alternatives, at most two) and replans unless the
  /// grasp closes in each; the first grasp that passed all else is kept when no replan does.
  /// Off by default: no gain measured (docs/results.md, the main job in its archive).
  bool check_alternatives{false};
  double perturbation_deg{1.5};
  double perturbation_mm{0.75};
  uint64_t seed{1};    ///< Of the planner (the same seed gives the same grasps).
  bool figures{true};  ///< Per-object top views and a scene overlay (PNG).
  /// Pick passes over a scan: pass 0 plans every product on the scan as it is; each pass after
  /// it plans the products not grasped yet with those grasped before taken off the belt (the
  /// order a cell picks them in), while progress is made. 1: the scan as it is only.
  int pick_passes{3};
  /// A grasp is robust when it holds where its fingertips land on the true scene and keeps this
  /// share of its planned SSM there (data with ground truth only).
  double min_ssm_share{0.8};
  LocalizeParams localize;
  grasp::FingertipParams fingertip;
  /// auto: proven optimal where the proof is short, never below the GA, and faster than the GA
  /// on the generated sets (README, "The main job").
  grasp::PlannerParams planner{.method = grasp::Method::kAuto};
  perception::TagDetectorParams detector;
};

/// One object's outcome, for the summary table.
struct ObjectOutcome {
  std::string scene;
  int index{0};
  std::string model;  ///< Library name, "model-free" or "unknown".
  bool registered{false};
  bool model_free{false};
  bool grasped{false};  ///< Verified pose (or model-free), accessible, force closed.
  double ssm{0}, epsilon{0};
  int nodes{0}, accessible{0};
  double time_ms{0};
  int pick_pass{0};  ///< The pass that planned it last (RunParams::pick_passes).
  std::optional<double> rotation_error_deg, translation_error_mm;  ///< Against ground truth.
  /// Where its fingertips land on the true scene (data with ground truth, a planned grasp).
  std::optional<evaluation::GraspAtTruth> at_truth;
  std::string reason;  ///< Why there is no grasp.
};

struct RunSummary {
  int scenes{0};
  int scenes_failed{0};
  int internal_errors{0};  ///< Of the failed scenes, those by an internal error (exit code 4).
  int resumed{0};          ///< Scenes kept from an earlier run (--resume).
  int objects{0};
  int grasped{0};
  /// Accepted grasps at the truth, per ground-truth object (at_truth.ground_truth_objects: the
  /// objects in the ground truth of the images that got through).
  evaluation::GraspTruthTally at_truth;
  double seconds{0};
  std::vector<ObjectOutcome> outcomes;
  std::vector<std::string> scene_errors;  ///< "scene: reason" for failed scenes.
};

/// Runs the whole pipeline on every scene: out_dir/scenes/<scene>.json, out_dir/poses_bop19.csv,
/// out_dir/figures/*.png and out_dir/summary.json. A scene that fails is reported and the others
/// go on; so is an object without a grasp. `batch`: threads, resume, shard, progress
/// (BatchParams); the summary is built from the scenes' JSONs.
/// @throws core::InputError for an unusable dataset, scene, models folder or calibration file.
RunSummary RunPipeline(const RunParams& params, const BatchParams& batch = {});

/// run's summary from its scenes' JSONs (batch.results and counts): the outcomes and tallies,
/// the BOP19 CSV (`csv`) and summary.json's counts and tallies (`summary_json`; the caller adds
/// command, shard, fingerprint, shard_images, seconds). Shared by run and merge.
RunSummary SummarizeRun(const BatchSummary& batch, std::string& csv, nlohmann::json& summary_json);

/// The summary table on screen: objects, model, pose error, SSM, epsilon, accessible nodes, time.
std::string SummaryTable(const RunSummary& summary);

}  // namespace stablegrasp::pipeline
