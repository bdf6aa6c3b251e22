#pragma once
/// @file run's evaluation stage: after inference has written an image's JSON, its estimates and
/// grasps against the image's ground truth (pose errors; every planned grasp's fingertips landed
/// on the true scene). The same code `evaluate` runs on a results folder (EvaluateImageGrasps).

#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>

#include "evaluation/grasps.h"
#include "geometry/model.h"

namespace stablegrasp::evaluation {

/// What a pose error needs of a model: the points it is measured over (PoseErrorPoints), its
/// symmetries, and the diameter whose half pairs an estimate with a true object.
struct PoseModel {
  core::Points3 error_points;
  geometry::Symmetry symmetry;
  double diameter{0};
};

/// The models the truth is evaluated with, by obj_id.
struct TruthModels {
  std::map<int, TrueModel> scene;  ///< The true scene's meshes and centres of mass.
  std::map<int, PoseModel> poses;
};

/// Adds to `image` (run's JSON of view `im_id` of `scene_dir`: "objects" with found, obj_id,
/// X_CO, the planned grasps; "X_CK"; "belt"."plane") what the scene's ground truth says of it:
/// per found object "pose_error" (rotation_deg, translation_mm, mssd_mm) against the true object
/// it is paired with (same model, within half its diameter, nearest first); per planned grasp
/// "at_truth" (or "at_truth_error"); "ground_truth_objects", "truth_objects_without_model" and
/// timings_ms.evaluate_at_truth. The true objects stand on `belt` (the cell's configuration the
/// run planned on), else on the run's table plane. An unreadable ground truth is noted as
/// "ground_truth_error" and adds nothing else: the inference's results stand.
void EvaluateRunImage(nlohmann::json& image, const std::string& scene_dir, int im_id,
                      const std::optional<geometry::Belt>& belt, const TruthModels& models,
                      double min_ssm_share);

}  // namespace stablegrasp::evaluation
