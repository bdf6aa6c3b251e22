#pragma once
/// @file Planar convex hulls and the Static Stability Margin of a point in a support polygon.
/// Shared by the grasp planner (support polygon of fingertips) and resting poses (support polygon
/// of a hull face).

#include <Eigen/Core>
#include <span>
#include <vector>

namespace stablegrasp::core {

/// Indices of the convex hull of `points`, counter-clockwise, collinear points dropped
/// (Andrew's monotone chain). Fewer than 3 indices means a degenerate hull.
std::vector<int> ConvexHull2D(std::span<const Eigen::Vector2d> points);

/// Signed Static Stability Margin: inside the convex hull of `support`, the smallest distance from
/// `point` to its edges; outside (or on a degenerate hull), minus the distance to the hull.
double StaticStabilityMargin(std::span<const Eigen::Vector2d> support,
                             const Eigen::Vector2d& point);

}  // namespace stablegrasp::core
