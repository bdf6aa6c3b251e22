#pragma once
/// @file 3-D convex hull (qhull, reentrant), with coplanar facets merged into polygons.

#include <vector>

#include "core/types.h"

namespace stablegrasp::geometry {

struct HullFacet {
  Eigen::Vector3d normal{0, 0, 1};        ///< Outward unit normal.
  double offset{0};                       ///< normal . x + offset = 0 on the facet.
  std::vector<Eigen::Vector3d> vertices;  ///< Unordered.
};

/// Facets of the convex hull of `points`; empty for degenerate (flat, collinear) input.
std::vector<HullFacet> ConvexHullFacets(const core::Points3& points);

}  // namespace stablegrasp::geometry
