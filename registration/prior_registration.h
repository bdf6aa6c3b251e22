#pragma once
/// @file Registration of a cluster to the model library with the belt prior: each product rests on
/// a stable face, so a pose is (resting pose, x, y, yaw), searched exhaustively on a yaw grid and
/// refined by point-to-plane ICP.

#include <string>

#include "perception/point_cloud.h"
#include "registration/model_library.h"

namespace stablegrasp::registration {

struct PriorRegistrationParams {
  double yaw_step_deg{6};        ///< Yaw grid of the coarse search.
  int max_resting_poses{8};      ///< Most probable resting poses tried per model.
  int score_points{150};         ///< Cluster points used for the coarse score.
  double inlier_distance{0.003};  ///< m, for scores and ICP correspondences.
  int icp_iterations{25};
  int refine_candidates{3};      ///< Best coarse hypotheses refined per model.
  double min_fitness{0.8};       ///< Below this inlier share the cluster is "unknown" ...
  double min_coverage{0.6};      ///< ... and below this share of the model's visible surface.
  double max_rmse{0.0025};       ///< m, likewise for the inlier RMSE.
};

struct PriorRegistration {
  bool found{false};
  std::string reason;  ///< Why no model fits, empty when found.
  int model{-1};       ///< Index into the library.
  int resting_pose{-1};
  core::Pose X_CO{core::Pose::Identity()};
  double fitness{0};   ///< Share of cluster points within inlier_distance of the posed model.
  double coverage{0};  ///< Share of the model's camera-facing samples within inlier_distance of the cluster.
  double rmse{0};      ///< m, of those inliers.
  double runner_up_score{0};  ///< Best fitness x coverage of any other model (identification margin).
};

/// Registers `cluster_C` (cell frame, belt at z = 0) to every library model. A pose must explain
/// the cluster (fitness) and the cluster must explain the posed model's surface facing the camera
/// at `camera_C` (coverage); the score is their product.
PriorRegistration RegisterWithRestingPrior(const perception::Cloud& cluster_C, const ModelLibrary& library,
                                           const Eigen::Vector3d& camera_C, const PriorRegistrationParams& params = {});

}  // namespace stablegrasp::registration
