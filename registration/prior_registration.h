#pragma once
/// @file Registration of a cluster to the model library with the belt prior: each product rests on
/// a stable face, so a pose is (resting pose, x, y, yaw), searched exhaustively on a yaw grid and
/// refined by point-to-plane ICP.

#include <string>

#include "perception/point_cloud.h"
#include "registration/model_library.h"

namespace stablegrasp::registration {

struct PriorRegistrationParams {
  double yaw_step_deg{12};  ///< Yaw grid of the coarse search (refined to a quarter step).
  int max_resting_poses{8};   ///< Most probable resting poses tried per model.
  /// m: a resting pose whose top differs from the cluster's (98th percentile) top by more is not
  /// tried (it cannot be the product; a partly occluded top only lowers the cluster's).
  double max_height_difference{0.008};
  int score_points{150};  ///< Cluster points used for the coarse score.
  double inlier_distance{
      0.004};  ///< m, for scores and ICP correspondences (about 2 sigma of the sensor at 1 m).
  int icp_iterations{25};
  /// ICP moves only x, y and the yaw, keeping the resting pose (products lie on the belt); false
  /// frees all six degrees of freedom.
  bool planar_icp{true};
  /// Weight of log(resting-pose probability) added to the score when choosing among hypotheses.
  double rest_prior_weight{0.01};
  int refine_candidates{6};         ///< Hypotheses (poses) refined per model ...
  double min_yaw_separation_deg{30};
  /// Hypotheses whose coarse score is below this share of the best one (of any model) skip ICP.
  double refine_score_ratio{0.7};  ///< ... of which two of one resting pose differ this much.      ///< Resting poses (best yaw each) refined per model.
  double shift_step{0.004};  ///< m, finest xy shift tried around the centroid placement ...
  int shift_levels{2};  ///< ... in this many levels from shift_step x 2^(levels-1) down, 3 x 3 each.
  int icp_points{400};  ///< Cluster points each hypothesis's ICP uses (the chosen one: all).
  double min_fitness{0.8};       ///< Below this inlier share the cluster is "unknown" ...
  double min_explained{0.7};     ///< ... or the render explains less ...
  double max_contradicted{0.1};  ///< ... or contradicts more ...
  double max_missed{0.2};        ///< ... or leaves more of the cluster's pixels uncovered.
  double max_rmse{0.003};        ///< m, likewise for the inlier RMSE.
};

/// The scan the cluster came from, for verification by rendering.
struct Observation {
  const core::DepthImage* depth{nullptr};  ///< m, the camera's depth image.
  core::CameraIntrinsics camera;
  core::Pose X_CK{core::Pose::Identity()};
};

struct PriorRegistration {
  bool found{false};
  std::string reason;  ///< Why no model fits, empty when found.
  int model{-1};       ///< Index into the library.
  int resting_pose{-1};
  core::Pose X_CO{core::Pose::Identity()};
  double fitness{0};       ///< Share of cluster points within inlier_distance of the posed model.
  double explained{0};     ///< Of the verification render (VerifyByRendering).
  double contradicted{0};  ///< Likewise.
  double missed{0};        ///< Likewise.
  double rmse{0};          ///< m, of those inliers.
  double score{0};
  double runner_up_score{0};  ///< Best score of any other model (identification margin).
};

/// Registers `cluster_C` (cell frame, belt at z = 0) to every library model. A pose must explain
/// the cluster (fitness), and the rendered model must agree with the observed depth (explained)
/// without being seen through (contradicted) and cover the cluster's pixels (missed); the score is
/// fitness x agreement x (1 - contradicted) x (1 - missed).
PriorRegistration RegisterWithRestingPrior(const perception::Cloud& cluster_C,
                                           const ModelLibrary& library,
                                           const Observation& observation,
                                           const PriorRegistrationParams& params = {});

/// Registers a cluster that may hold several touching products: the whole cluster first; when no
/// model explains it, it is split in the top view (k-means, k = 2 .. max_parts, farthest-point
/// seeds) and the split whose parts are all found with the best total score is kept. Returns one
/// result per product (a single not-found result when nothing fits).
std::vector<PriorRegistration> RegisterTouching(const perception::Cloud& cluster_C,
                                                const ModelLibrary& library,
                                                const Observation& observation,
                                                const PriorRegistrationParams& params = {},
                                                int max_parts = 6);

/// Renders the whole posed model from the camera and compares with the observed depth: `explained`
/// is the share of rendered pixels whose observed depth agrees (within `tolerance`), `contradicted`
/// the share where the camera sees through the model (observed depth farther by more than the
/// tolerance). Occluded pixels (observed nearer) count as neither. `missed` is the share of the
/// cluster's own pixels that the model does not cover (a model too small for the product).
struct Verification {
  double explained{0};
  double contradicted{0};
  double missed{0};
  /// Mean over rendered pixels of max(0, 1 - (residual / agreement_width)^2) where the depth
  /// agrees, 0 elsewhere: like `explained`, but a pose a few millimetres off scores less than an
  /// exact one. The width (3 mm, about 1.5 sigma of the sensor at 1 m) measured better than the
  /// 6 mm tolerance itself on seeds 21 and 31 (recall 91.4 -> 92.9 %, 90.8 -> 92.3 %).
  double agreement{0};
  int rendered{0};
};
Verification VerifyByRendering(const LibraryModel& model, const core::Pose& X_CO,
                               const Observation& observation,
                               const std::vector<int>& cluster_pixels, double tolerance = 0.006,
                               double agreement_width = 0.003);

/// The sorted, unique pixel indices (y * width + x) of a cluster: the pixels its points came
/// from, or where they project when the cloud carries none.
std::vector<int> ClusterPixels(const perception::Cloud& cluster, const Observation& observation);

}  // namespace stablegrasp::registration
