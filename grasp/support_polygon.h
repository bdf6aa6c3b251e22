#pragma once
/// @file The support polygon and the Static Stability Margin (paper Eq. 3), in the plane
/// orthogonal to gravity.

#include <span>
#include <vector>

#include "core/types.h"

namespace stablegrasp::grasp {

/// An orthonormal basis (u, v) of the plane orthogonal to a gravity direction; (u, v, -g) is
/// right-handed, so a top view looks against gravity.
struct PlaneProjection {
  Eigen::Vector3d u{1, 0, 0};
  Eigen::Vector3d v{0, 1, 0};
  static PlaneProjection OrthogonalTo(const Eigen::Vector3d& gravity);
  Eigen::Vector2d Project(const Eigen::Vector3d& p) const { return {u.dot(p), v.dot(p)}; }
};

/// Indices of the convex hull of `points`, counter-clockwise, collinear points dropped
/// (Andrew's monotone chain). Fewer than 3 indices means a degenerate hull.
std::vector<int> ConvexHull2D(std::span<const Eigen::Vector2d> points);

/// Signed Static Stability Margin: inside the convex hull of `contacts`, the smallest distance from
/// `com` to its edges; outside (or on a degenerate hull), minus the distance from `com` to the hull.
double StaticStabilityMargin(std::span<const Eigen::Vector2d> contacts, const Eigen::Vector2d& com);

}  // namespace stablegrasp::grasp
