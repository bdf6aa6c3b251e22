#pragma once
/// @file The 6-D wrench hull (qhull, reentrant) and the Ferrari-Canny L1 epsilon: Liu's check of a
/// grasp, as the paper verifies its results.

#include <string>

#include "grasp/friction_cone.h"

namespace stablegrasp::grasp {

struct WrenchHull {
  bool full_dimensional{false};  ///< False for coplanar/collinear wrenches: never force closure.
  bool force_closure{false};     ///< Origin strictly inside the hull (epsilon > tolerance).
  /// Distance from the origin to the nearest facet of the hull (Ferrari-Canny L1 quality, unit
  /// cone edges, torques scaled by the torque scale); 0 when not force closure.
  double epsilon{0};
  /// Signed distance from the origin to the nearest facet plane: negative outside the hull.
  double signed_distance{0};
  int facets{0};
  std::string reason;  ///< Why it is not force closure, empty otherwise.
};

/// Convex hull of the columns of `wrenches` (6 x k) with qhull: unmerged facets ("Q0") first,
/// merged and triangulated ("Qt") when that stops on a precision error; `merged_only` runs "Qt"
/// alone (the reference the tests compare with). Degenerate input yields full_dimensional = false
/// with qhull's reason, never an exception.
WrenchHull AnalyzeWrenchHull(const Wrenches& wrenches, double tolerance = 1e-12,
                             bool merged_only = false);

}  // namespace stablegrasp::grasp
