#pragma once
/// @file What the stages of the resting-prior search share (internal to registration/): small
/// pose helpers, the cluster prepared once for every stage, and the context the stages after the
/// coarse search run in (their ICP and evaluation, timed).

#include <Eigen/Geometry>
#include <algorithm>
#include <vector>

#include "core/types.h"
#include "perception/point_cloud.h"
#include "registration/model_library.h"
#include "registration/prior_registration.h"

namespace stablegrasp::registration {

/// Radians between the orientations of two poses.
inline double Turn(const core::Pose& a, const core::Pose& b) {
  return Eigen::AngleAxisd(a.linear().transpose() * b.linear()).angle();
}

/// The turn by `radians` about the unit `axis` through `c` (a point of the frame it acts in).
inline core::Pose TurnAbout(const Eigen::Vector3d& c, const Eigen::Vector3d& axis, double radians) {
  core::Pose turn = core::Pose::Identity();
  turn.linear() = Eigen::AngleAxisd(radians, axis).toRotationMatrix();
  turn.translation() = c - turn.linear() * c;
  return turn;
}

/// m: how much larger than the part's footprint a cluster may look (rim pixels, lateral noise).
inline constexpr double kSizeTolerance = 0.006;
/// m: how far a feature-aligned pose's lowest point may be from the belt.
inline constexpr double kBeltContact = 0.003;
/// Cluster points the point pair poses are refined on (an even share of a larger cluster).
inline constexpr int kPointPairIcpPoints = 3000;

/// m: parts up to this size (bounding-box diagonal; the catalogue's are 40-90 mm) use the search
/// steps as given; a larger part scales them by its size over this (a 270 mm box: x 2.7), as its
/// first placement from a partial view is off by more.
inline constexpr double kReferenceSize = 0.1;
inline double SizeScale(const LibraryModel& m) {
  return std::max(1.0, m.diameter / kReferenceSize);
}

/// The indices 0, k, 2k, ... of n items with k = max(1, n / most): every item up to `most`, an
/// even share of more (at most twice `most`).
std::vector<Eigen::Index> EvenShare(Eigen::Index n, Eigen::Index most);

/// The parameters for a cluster: the inlier distance, depth tolerance and height difference grown
/// to 2, 3 and 3 sigma of the sensor at the cluster's distance from the camera, and the RMSE
/// bound to 1.5 sigma, where that is more.
PriorRegistrationParams AtClusterDepth(PriorRegistrationParams p, const perception::Cloud& cluster,
                                       const Observation& obs);

/// A cluster as the resting-prior stages read it, computed once.
struct PreparedCluster {
  const perception::Cloud* cloud{nullptr};  ///< Every point (fitness and RMSE).
  core::Points3 score_points;               ///< The coarse score's even share (score_points).
  /// ICP of every hypothesis uses at most icp_points points (`thinned`: fewer than the cloud's);
  /// the chosen pose is polished on all of them up to kPolishPoints.
  core::Points3 icp_points;
  bool thinned{false};
  core::Points3 polish_points;
  Eigen::Vector2d centroid{Eigen::Vector2d::Zero()};     ///< m, top view (cell x, y).
  Eigen::Vector3d centroid_C{Eigen::Vector3d::Zero()};   ///< The same on the belt (z = 0).
  Eigen::Vector3d view_dir_C{Eigen::Vector3d::UnitZ()};  ///< Unit, from the cluster to the camera.
  double top{0};  ///< m, the 98th percentile of the points' heights (robust to outliers).
  Eigen::Vector2d size{Eigen::Vector2d::Zero()};  ///< TopViewSize of the points.
  std::vector<int> pixels;                        ///< ClusterPixels.
};

/// Points of a cluster the final ICP steps use at most.
inline constexpr int kPolishPoints = 4000;

PreparedCluster PrepareCluster(const perception::Cloud& cluster, const Observation& obs,
                               const PriorRegistrationParams& p);

/// The stages after the coarse search run with these: the cluster, the library, the scan and the
/// parameters at the cluster's depth; their ICP and evaluations add their time to `times`, and
/// the scores they keep go to `best_score`.
struct SearchContext {
  const PreparedCluster& cluster;
  const ModelLibrary& library;
  const Observation& obs;
  const PriorRegistrationParams& p;
  RegistrationTimes& times;
  /// Per model, the best score of its evaluated poses (PriorRegistration::runner_up_score).
  std::vector<double>& best_score;

  /// ICP with p's distance, iterations, deadline and `sunk` (z free when planar).
  core::Pose TimedIcp(const core::Points3& points, const LibraryModel& m, const core::Pose& X_CO,
                      bool planar) const;
  /// EvaluatePose of model `mi` at X_CO on the whole cluster.
  PriorRegistration Evaluate(int mi, const core::Pose& X_CO) const;
  /// Raises best_score of e's model to e's score.
  void Record(const PriorRegistration& e) const;
};

}  // namespace stablegrasp::registration
