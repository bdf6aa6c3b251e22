#pragma once
/// @file Mass properties of a closed triangle mesh by the divergence theorem.

#include "core/types.h"

namespace stablegrasp::geometry {

/// Rigid-body properties of a homogeneous solid bounded by a closed mesh.
struct MassProperties {
  double volume{0};        ///< m^3, positive for an outward-oriented mesh.
  double surface_area{0};  ///< m^2.
  Eigen::Vector3d center_of_mass{Eigen::Vector3d::Zero()};  ///< m, mesh frame.
  /// Inertia about the centre of mass per unit density (m^5); multiply by kg/m^3 for kg m^2.
  Eigen::Matrix3d unit_inertia{Eigen::Matrix3d::Zero()};
  /// Area-weighted centroid of the surface (m): a fallback centre for open meshes.
  Eigen::Vector3d surface_centroid{Eigen::Vector3d::Zero()};
};

/// Exact for a closed polyhedron (signed tetrahedra against the vertex centroid). For an open
/// mesh the volume terms are meaningless: check CheckTopology() first.
MassProperties ComputeMassProperties(const core::TriangleMesh& mesh);

/// Returns `mesh` with every face flipped when its signed volume is negative (inside-out files).
core::TriangleMesh OrientOutward(core::TriangleMesh mesh);

}  // namespace stablegrasp::geometry
