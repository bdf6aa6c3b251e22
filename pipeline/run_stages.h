#pragma once
/// @file The stages of `run` on one image, and what passes between them (internal to pipeline/):
/// the models planning needs (RunModels), the scene a product is planned in (PlanningScene), one
/// product's plan and its verification, and the image from its scan to its JSON (RunImage).

#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "evaluation/run_truth.h"
#include "geometry/raycaster.h"
#include "grasp/accessibility.h"
#include "grasp/footprint.h"
#include "grasp/planner.h"
#include "pipeline/figures.h"
#include "pipeline/run.h"

namespace stablegrasp::pipeline {

/// Per model, what planning needs besides the library's surface samples.
struct PlanningModel {
  Eigen::Vector3d center_of_mass_O{Eigen::Vector3d::Zero()};
  double mass{0};              ///< kg
  grasp::Footprint footprint;  ///< Of the library's surface samples, object frame.
};

/// The models of a run, loaded once: the library registration matches against, what planning
/// needs of each, and what the evaluation at the truth needs (by obj_id).
struct RunModels {
  RunModels(registration::LoadedModels loaded, const RunParams& params);
  registration::LoadedModels loaded;
  registration::ModelLibrary library;
  std::vector<PlanningModel> planning;
  evaluation::TruthModels truth;
};

/// The footprint's parameters for this run's fingertip.
grasp::FootprintParams FootprintFor(const RunParams& p);

/// The scene one product is planned in: the image, the models, the pick pass's Embree scene
/// (the belt and the products still on it), everything as registered (what explains the depth),
/// the belt's meshes and the frames.
struct PlanningScene {
  const datasets::SceneView& view;
  const RunModels& models;
  const RunParams& params;
  grasp::AccessScene access;
  const geometry::Raycaster* depth_scene{nullptr};
  /// The belt's meshes (surface and rails) at support_pose, for scenes of one product.
  const std::vector<core::TriangleMesh>& support;
  core::Pose support_pose{core::Pose::Identity()};
  core::Pose X_CK{core::Pose::Identity()};
  core::Pose X_RC{core::Pose::Identity()};
};

/// The product at one of the registration's alternative poses (PriorRegistration::alternatives)
/// alone on the belt: where the fingertips would land were it lying that way.
struct AlternativePose {
  geometry::Raycaster caster;
  grasp::AccessScene access;
  int geometry{-1};
  Eigen::Vector3d center_of_mass_C{Eigen::Vector3d::Zero()};
  double turn_deg{0};  ///< From the estimate.
};
using AlternativePoses = std::vector<std::unique_ptr<AlternativePose>>;

/// A planned grasp as the verification sees it: its contacts and approach paths, the problem it
/// was planned in and the plan's torque scale.
struct GraspToVerify {
  int geometry{-1};  ///< The product's id in the access scene.
  bool model_free{false};
  const core::SurfaceNodes& contacts;
  const core::Points3& approach;
  const grasp::GraspProblem& problem;
  double torque_scale{0};
};

struct GraspVerification {
  std::vector<int> failing;       ///< Fingers that failed; empty when verified.
  bool alternatives_only{false};  ///< Every check passed but an alternative pose's.
  std::string reason;
  nlohmann::json report;
};

/// What the planner did not use, for the chosen contacts: the fine sweep of each fingertip onto
/// the scene it planned in (grasp::LandFingertips; accessibility's capsule rays only sample it),
/// which must arrive at the contact on its own object first; the closure where they land, under
/// small pose errors (RunParams::pose_perturbations) and in the registration's alternative poses;
/// and the paths against the measured depth (grasp::CheckDepthClearance), where matter that no
/// model explains blocks them. The approach paths of two fingers must not cross.
GraspVerification VerifyGrasp(const PlanningScene& scene, const GraspToVerify& grasp,
                              const AlternativePoses& alternatives);

/// One product's grasp: its JSON (LocalizedObjectToJson's, the grasp, contacts in C, R and O,
/// its verification and timings), and what the pick passes and the overlay need.
struct ObjectGrasp {
  nlohmann::json json;
  bool grasped{false};
  int nodes{0};  ///< Planned over (0: not planned).
  std::optional<OverlayObject> overlay;
};

/// Plans, verifies and reports one localized product; `geometry` is its id in the access scene,
/// `cluster` its points, `figure_path` where its top view goes ("" for none).
ObjectGrasp PlanObject(const PlanningScene& scene, const LocalizedObject& object,
                       const perception::Cloud& cluster, int geometry,
                       const std::string& figure_path);

/// What run writes of one image: the cell frame, the belt, the segments (and the label image),
/// every product's grasp over the pick passes, the overlay figure. Inference only: the image's
/// ground truth is never read here.
/// Returns the belt of the cell's configuration it planned on (none: a table), which the
/// evaluation at the truth puts the true objects on.
/// @throws core::InputError when the image cannot be processed (no belt, no cell frame).
std::optional<geometry::Belt> RunImage(const datasets::BopImage& image, const RunModels& models,
                                       const RunParams& params, const CellFrameParams& frame,
                                       const std::optional<core::Pose>& X_RC, nlohmann::json& j);

}  // namespace stablegrasp::pipeline
