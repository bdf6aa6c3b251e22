#pragma once
/// @file The support polygon and the Static Stability Margin (paper Eq. 3), in the plane
/// orthogonal to gravity.

#include "core/polygon2d.h"
#include "core/types.h"

namespace stablegrasp::grasp {

using core::ConvexHull2D;
using core::StaticStabilityMargin;

/// An orthonormal basis (u, v) of the plane orthogonal to a gravity direction; (u, v, -g) is
/// right-handed, so a top view looks against gravity.
struct PlaneProjection {
  Eigen::Vector3d u{1, 0, 0};
  Eigen::Vector3d v{0, 1, 0};
  static PlaneProjection OrthogonalTo(const Eigen::Vector3d& gravity);
  Eigen::Vector2d Project(const Eigen::Vector3d& p) const { return {u.dot(p), v.dot(p)}; }
};

}  // namespace stablegrasp::grasp
