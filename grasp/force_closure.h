#pragma once
/// @file Force-closure tests fast enough for the planner's inner loop. The authoritative check of a
/// returned grasp is the wrench hull (wrench_hull.h); these agree with it away from the boundary.

#include "core/types.h"
#include "grasp/friction_cone.h"

namespace stablegrasp::grasp {

/// Result of the linear-programming force-closure test.
struct ClosureTest {
  bool force_closure{false};
  /// k * max over weights of the smallest weight, for weights >= 0 summing to 1 that balance the k
  /// primitive wrenches: 1 when equal weights balance, 0 on or outside the boundary.
  double margin{0};
};

/// Is the origin strictly inside the convex hull of the columns of `wrenches` (6 x k)? Solves
/// max t s.t. W l = 0, sum(l) = 1, l >= t with a small dense two-phase simplex (much faster than
/// GLPK on these 7-row problems, which matters at thousands of calls per plan; GLPK is the
/// oracle in the tests). A hull that is not
/// full-dimensional (coplanar or collinear contacts) is never force closure.
ClosureTest TestForceClosure(const Wrenches& wrenches, double tolerance = 1e-9);

/// Does the wrench hull of the columns of `wrenches` have epsilon (the distance from the origin to
/// its nearest facet, as AnalyzeWrenchHull) >= `min_epsilon`? Decided mostly by the LP above:
/// the hull contains the ball of radius e when it contains the 12 points +-sqrt(6) e along the
/// axes (their hull, a cross-polytope, holds that ball), and it cannot when it misses one of the
/// points +-e along them; only a grasp between the two is sent to the hull (qhull). 12 LPs cost
/// tens of microseconds, the hull milliseconds.
bool ClosedWithMargin(const Wrenches& wrenches, double min_epsilon);

/// A necessary condition for force closure with three contacts: three forces in equilibrium lie
/// in one plane through their points, here the plane of the contacts, so each friction cone (of
/// its mu; the linearised cones lie inside the round ones) must meet that plane, its normal within
/// the friction angle of it. False means not closed; true decides nothing. Collinear contacts:
/// true (the LP decides).
bool ConesMeetTheContactPlane(const core::Points3& positions, const core::Points3& outward_normals,
                              const double* mu);

/// The paper's Eq. 2: is the projection of the centre of mass on the plane orthogonal to gravity
/// inside the intersection of the projected friction cones of all contacts?
bool ProjectedComInsideCones(const core::Points3& positions, const core::Points3& outward_normals,
                             const Eigen::Vector3d& center_of_mass, const Eigen::Vector3d& gravity,
                             double mu, int edges);

}  // namespace stablegrasp::grasp
