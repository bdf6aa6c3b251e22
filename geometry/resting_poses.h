#pragma once
/// @file Stable resting poses of a rigid part on a horizontal plane, from its convex hull.

#include <vector>

#include "core/types.h"

namespace stablegrasp::geometry {

/// The part resting on a face of its convex hull on the plane z = 0 of the cell, gravity -z.
struct RestingPose {
  Eigen::Matrix3d R_CO{Eigen::Matrix3d::Identity()};  ///< Orientation (any yaw about z may follow).
  double height{0};  ///< m, z of the object origin so that the part touches z = 0.
  Eigen::Vector3d normal_O{0, 0, -1};  ///< Outward normal of the resting face, object frame.
  double margin{0};  ///< m, distance of the projected centre of mass to the face's edges.
  /// Quasi-static probability: the solid angle of the face seen from the centre of mass, shared
  /// among the stable faces (normalised to sum to 1).
  double probability{0};
};

/// Stable resting poses (centre of mass projecting inside the face by more than `min_margin`, or
/// by any positive margin when no face reaches it, as for smooth parts), most probable first.
/// Empty only for degenerate (flat) meshes.
std::vector<RestingPose> ComputeRestingPoses(const core::TriangleMesh& mesh,
                                             const Eigen::Vector3d& center_of_mass,
                                             double min_margin = 0.5e-3);

/// X_CO for `pose` moved to (x, y) on the plane and turned by `yaw` (rad) about the cell's z axis.
core::Pose PlaceOnPlane(const RestingPose& pose, double x, double y, double yaw);

}  // namespace stablegrasp::geometry
