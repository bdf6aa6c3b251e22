#pragma once
/// @file Grasps evaluated at the truth, for `run` on data with ground truth and for `evaluate`:
/// each planned grasp's fingertips move in along their reported approaches onto the true scene
/// (the belt and rails, every ground-truth object at its true pose) and the grasp must hold where
/// they land (grasp::CheckGraspHolds). Evaluation code: it reads the truth, inference never does.

#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "datasets/bop.h"
#include "geometry/raycaster.h"
#include "grasp/landing.h"

namespace stablegrasp::evaluation {

/// What the true scene needs of a model: its mesh (object frame, m) and centre of mass.
struct TrueModel {
  const core::TriangleMesh* mesh{nullptr};
  Eigen::Vector3d center_of_mass_O{Eigen::Vector3d::Zero()};
};

/// The ground-truth objects (indices into `truth`) that nothing rests on: fewer than 5 % of the
/// rays straight up (the cell's z) from their upward-facing surface meet another object. Poses
/// as TrueGraspScene takes them (X_CO, else X_CK * X_KO); an object without a model is neither
/// top layer nor covers another. A pile's measure: its top layer can be grasped first.
std::vector<int> TopLayer(const std::vector<datasets::GroundTruth>& truth,
                          const std::map<int, TrueModel>& models, const core::Pose& X_CK);

/// The true scene of one image.
class TrueGraspScene {
 public:
  /// Every object of `truth` at its true cell pose (X_CO where the dataset gives it, else
  /// X_CK * X_KO with the image's calibrated camera: a public dataset has no cell of its own) on
  /// the cell's belt and rails, or, without a belt, on a table plane at `table_height`. Objects
  /// whose obj_id has no model are left out and counted in missing_models(); so are the ground-
  /// truth indices in `picked` (taken off the belt by earlier grasps in the pick order), which
  /// count neither as missing nor as objects().
  TrueGraspScene(const std::vector<datasets::GroundTruth>& truth,
                 const std::map<int, TrueModel>& models, const std::optional<geometry::Belt>& belt,
                 double table_height, const core::Pose& X_CK, const std::vector<int>& picked = {});
  const grasp::HoldingScene& scene() const { return scene_; }
  /// The ground-truth index a geometry id stands for; -1 for the belt, rails or table.
  int TruthIndex(int geometry) const;
  int objects() const { return objects_; }
  int missing_models() const { return missing_; }

 private:
  std::unique_ptr<geometry::Raycaster> caster_;
  grasp::HoldingScene scene_;
  std::vector<int> truth_of_geometry_;
  int objects_{0}, missing_{0};
};

/// A planned grasp as `run` reports it (cell frame).
struct PlannedGrasp {
  core::SurfaceNodes contacts_C;  ///< Planned contacts and outward normals.
  core::Points3 free_path_C;      ///< Unit, away from each contact (minus the JSON's "approach").
  double ssm{0};                  ///< m, as planned.
  bool grasped{false};            ///< run accepted it (force closed, verified).
  /// The pick pass it was planned in: 0 on the scan as it is, k once the products grasped in
  /// passes before k are gone (and, at the truth, the true objects their grasps hold).
  int pick_pass{0};
  grasp::HoldParams params;       ///< Fingertip, planning mu, cones, min_epsilon, torque scale.
};

/// The planned grasp of one object of a `run` scene JSON ("contacts"."C", "grasp",
/// "accessibility"); nothing when the object has no grasp.
/// @throws core::InputError for a malformed object.
std::optional<PlannedGrasp> PlannedGraspFromJson(const nlohmann::json& object);

struct GraspAtTruth {
  grasp::HoldCheck check;
  int truth_index{-1};  ///< The ground-truth object the fingers touched most; -1 for none.
  bool robust{false};   ///< Holds and keeps at least min_ssm_share of its planned SSM.
  int pick_pass{0};     ///< As planned (PlannedGrasp::pick_pass).
};
GraspAtTruth EvaluateGraspAtTruth(const TrueGraspScene& truth, const PlannedGrasp& grasp,
                                  double min_ssm_share);

/// The object's "at_truth" JSON: holds_at_truth, accessible_at_truth, landed, truth_index,
/// ssm_at_truth, ssm_kept, epsilon_at_truth, robust, reason, and per finger its landing (outcome,
/// shortfall_mm, contact, normal, normal_change_deg from the planned normal).
nlohmann::json GraspAtTruthToJson(const GraspAtTruth& g, const PlannedGrasp& planned);

/// What the tally and the table need back from GraspAtTruthToJson's JSON (holds, accessible and
/// landed, truth_index, robust, ssm_kept, epsilon_at_truth, reason, pick_pass).
GraspAtTruth GraspAtTruthFromJson(const nlohmann::json& j);

/// Pooled over images, per ground-truth object: held when a grasp that run accepted holds it.
struct GraspTruthTally {
  int ground_truth_objects{0};
  int grasps{0};      ///< Accepted grasps evaluated.
  int held{0};        ///< Ground-truth objects an accepted grasp holds.
  int held_first_pass{0};  ///< ... an accepted grasp of pick pass 0 (the scan as it is).
  int accessible{0};  ///< ... that an accepted grasp's fingers all reach, nothing in the way.
  int robust{0};      ///< ... that an accepted grasp holds with >= min_ssm_share of its SSM.
  std::vector<double> ssm_kept, epsilon;  ///< Accepted grasps whose fingers all landed.
  /// Ground-truth objects left out of the true scenes for want of a model (counted in
  /// ground_truth_objects all the same).
  int without_model{0};
  /// Ground-truth objects no accepted grasp holds, by why: "no accepted grasp" (none of the
  /// accepted grasps is on it: not localized, taken for another model, or no grasp passed), else
  /// the kind of reason at the truth of its first accepted grasp (finger numbers and the
  /// parenthesised details left out: "finger N met another object first").
  std::map<std::string, int> not_held;
  int off_truth{0};  ///< Accepted grasps on no ground-truth object (a wrong model, a phantom).
  /// Ground-truth objects of the top layer (TopLayer: nothing rests on them), and those held.
  int top_layer{0}, top_layer_held{0};
  /// One image: its ground-truth object count, its accepted grasps' evaluations and the truth
  /// indices of its top layer.
  void AddImage(int truth_objects, const std::vector<GraspAtTruth>& accepted,
                const std::vector<int>& top = {});
  nlohmann::json ToJson() const;
  std::string Line() const;  ///< For the screen.
};

struct GraspEvaluation {
  GraspTruthTally tally;
  int images{0};  ///< Images whose results held planned grasps.
  std::string table;  ///< For the screen; empty when no result holds a grasp.
};

/// The truth indices the accepted grasps in `evaluated` hold: taken off the belt before the next
/// pick pass (a grasp that does not hold at the truth leaves its object where it was).
void AddPicked(const std::vector<GraspAtTruth>& evaluated, const std::vector<bool>& accepted,
               std::vector<int>& picked);

/// One planned grasp of an image at the truth: the object it belongs to in the image's JSON,
/// and its evaluation, or why there is none (a true scene that cannot be built for it).
struct ObjectAtTruth {
  size_t object{0};
  PlannedGrasp planned;
  std::optional<GraspAtTruth> at_truth;
  std::string error;
};
struct ImageAtTruth {
  std::vector<ObjectAtTruth> grasps;  ///< Every planned grasp of the image, in object order.
  std::vector<GraspAtTruth> accepted;  ///< Of those run accepted, for the tally.
  int missing_models{0};  ///< Ground-truth objects without a model (left out of the scenes).
};

/// The planned grasps of one `run` image JSON (its objects, "X_CK", "belt"."plane") at `truth`,
/// pass by pass in its pick order (a pass's true scene without the objects held by accepted
/// grasps of the passes before), on `belt` when the cell has one, else on the table plane the
/// run found. `models` by obj_id.
/// @throws core::InputError for a malformed JSON.
ImageAtTruth EvaluateImageGrasps(const nlohmann::json& result,
                                 const std::vector<datasets::GroundTruth>& truth,
                                 const std::map<int, TrueModel>& models,
                                 const std::optional<geometry::Belt>& belt, double min_ssm_share);

/// The grasps of a `run` output folder (out_dir/scenes/*.json) at the dataset's truth, image by
/// image as in `run`, pass by pass in its pick order (a pass's true scene without the objects
/// held by accepted grasps of the passes before): the belt from scene_cell.json (configuration), else the table plane the run
/// found; every planned grasp evaluated, the tally over accepted ones. Adds "grasps" (the tally,
/// per-object results and failures) to results_dir/evaluation.json. An image whose ground truth
/// or result is malformed is listed in the failures; the others go on.
GraspEvaluation EvaluateGrasps(const std::string& dataset_dir, const std::string& results_dir,
                               const std::string& split = "test", double min_ssm_share = 0.8);

}  // namespace stablegrasp::evaluation
